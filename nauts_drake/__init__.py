"""nauts-drake: NAUTS (negotiation between navigation policies) as a Drake diagram controller."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("nauts-drake")
except PackageNotFoundError:  # running from a source tree that was not installed
    __version__ = "0+unknown"
