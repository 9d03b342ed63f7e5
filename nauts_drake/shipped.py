"""Where the files the package ships live, and how a name or a relative path finds one.

Shipped: the Husky model, the policy, negotiation and baseline models (`models/`), the
scenario diagrams, the benchmark's base diagram and suites file (`diagrams/`). A reader of the
repository finds them at its top, where the design card puts them; the package reaches them as
`nauts_drake/_shipped/models` and `nauts_drake/_shipped/diagrams`, two links to those folders
that the wheel's build follows and copies (package data, `pyproject.toml`). So a checkout, an
editable install and an installed wheel find the same files the same way, through
`importlib.resources`; no module computes a path from its own file to the repository.

Relative model paths (as diagrams write them, `models/policies/MaxSpeed.npz`) resolve against
the working folder first, then against the shipped files; a diagram that is not a shipped one
also looks beside itself first (`ModelPathResolver`, used when a diagram is loaded).
"""

from __future__ import annotations

import subprocess
import textwrap
from collections.abc import Callable
from importlib.resources import files
from pathlib import Path

from nauts_drake.io import ModelArchiveProblem, UserInputError

SHIPPED_PACKAGE = "nauts_drake"
SHIPPED_FOLDER = "_shipped"


class ShippedFileError(UserInputError):
    """A shipped file or diagram cannot be found (a broken install, or an unknown name)."""


def ShippedRoot() -> Path:
    """The folder holding `models/` and `diagrams/` as shipped with this install; raises
    `ShippedFileError` when they are missing."""
    root = _Root()
    if not (root / "models").is_dir() or not (root / "diagrams").is_dir():
        raise ShippedFileError(f"{root}: the package's shipped models and diagrams are missing "
                               f"(a broken install; reinstall nauts-drake)")
    return root


def ShippedPath(relative: str | Path) -> Path:
    """A shipped file by its path in the repository, e.g. `models/husky/husky.sdf` (it may not
    exist: the caller says what it needed it for; computing it never fails, so modules may
    keep shipped paths as constants)."""
    return _Root() / relative


def ShippedDiagramNames() -> list[str]:
    """The shipped scenario diagrams by name (`tall_grass`, ...), sorted."""
    return sorted(p.stem for p in (ShippedRoot() / "diagrams").glob("*.yaml"))


def ShippedDiagramSummary(name: str, width: int = 88) -> str:
    """A shipped diagram's opening comment (what the scenario is), shortened to `width`."""
    lines = []
    for line in ShippedPath(f"diagrams/{name}.yaml").read_text().splitlines():
        if not line.startswith("#"):
            break
        text = line.lstrip("#").strip()
        if text.startswith("nauts-drake "):
            break
        lines.append(text)
    return textwrap.shorten(" ".join(lines), width, placeholder=" ...")


def ResolveDiagram(text: str | Path) -> Path:
    """A diagram argument as the user typed it: a path that exists wins; else a relative path
    that exists in the shipped files (`diagrams/tall_grass.yaml` from any folder); else the name
    of a shipped diagram (`tall_grass`, `tall_grass.yaml`). Raises `ShippedFileError` listing
    the shipped names when it is none of these."""
    path = Path(text).expanduser()
    if path.exists():
        return path
    if not path.is_absolute() and ShippedPath(path).is_file():
        return ShippedPath(path)
    name = path.name.removesuffix(".yaml")
    names = ShippedDiagramNames()
    if path.parent == Path(".") and name in names:
        return ShippedPath(f"diagrams/{name}.yaml")
    raise ShippedFileError(f"{text}: no such diagram file, nor a shipped diagram's name "
                           f"(shipped: {', '.join(names)}; `nauts-drake diagrams` lists them)")


def IsShipped(path: str | Path) -> bool:
    """Whether `path` is one of the shipped files (a shipped diagram, a shipped model), by
    where it really lies (in a checkout the shipped folders are the repository's own)."""
    resolved = Path(path).resolve()
    return any(resolved.is_relative_to((_Root() / kind).resolve())
               for kind in ("models", "diagrams"))


def ResolveModelPath(path: str | Path) -> Path:
    """A model path as a diagram or a config writes it: absolute, relative to the working
    folder, or relative to the shipped files (`models/policies/MaxSpeed.npz`), tried in that
    order. Raises `UserInputError` naming the places it looked when it is in none."""
    candidate = Path(path).expanduser()
    if candidate.is_absolute():
        if candidate.exists():
            return candidate
        raise UserInputError(f"{path}: no such model file")
    found = _FindRelative(candidate)
    if found is not None:
        return found
    raise UserInputError(f"{path}: no such model file (looked in the working folder "
                         f"{Path.cwd()} and in the shipped files {ShippedRoot()})")


def ModelPathResolver(diagram: str | Path) -> Callable[[str], tuple[str, str | None]]:
    """For a diagram being loaded: a function from a model path written in it to (the path to
    keep, what is wrong or None: missing, or unreadable as a model file). A shipped diagram's
    relative paths are kept as written (they resolve against the shipped files); a user's
    diagram looks beside itself first, and a path found there is kept absolute, so the run
    finds it from any working folder."""
    folder = Path(diagram).resolve().parent
    shipped_diagram = IsShipped(diagram)

    def resolve(path: str) -> tuple[str, str | None]:
        candidate = Path(path).expanduser()
        if candidate.is_absolute():
            return path, (ModelArchiveProblem(candidate) if candidate.exists() else
                          f"{path}: no such model file")
        places = []
        if not shipped_diagram:
            if (folder / candidate).exists():
                return str(folder / candidate), ModelArchiveProblem(folder / candidate)
            places.append(f"beside the diagram in {folder}")
        found = _FindRelative(candidate)
        if found is not None:
            return path, ModelArchiveProblem(found)
        places += [f"in the working folder {Path.cwd()}", f"in the shipped files "
                   f"{ShippedRoot()}"]
        return path, f"{path}: no such model file (looked {', '.join(places)})"

    return resolve


def CheckoutRoot() -> Path | None:
    """The git checkout this package runs from (an editable install), or None for an installed
    wheel: the package must be the checkout's own top-level `nauts_drake` folder (a wheel
    installed into a venv that happens to sit inside some checkout is not that checkout)."""
    package = Path(str(files(SHIPPED_PACKAGE))).resolve()
    try:
        top = subprocess.run(["git", "-C", str(package), "rev-parse", "--show-toplevel"],
                             capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return None
    if top.returncode != 0:
        return None
    root = Path(top.stdout.strip()).resolve()
    return root if root / SHIPPED_PACKAGE == package else None


def _FindRelative(candidate: Path) -> Path | None:
    """A relative model path in the working folder, else in the shipped files, else None."""
    for found in (candidate, ShippedRoot() / candidate):
        if found.exists():
            return found
    return None


def _Root() -> Path:
    return Path(str(files(SHIPPED_PACKAGE) / SHIPPED_FOLDER))
