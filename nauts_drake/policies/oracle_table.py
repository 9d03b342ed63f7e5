"""The learned oracle's table file (`!OracleLearned`; nauts_drake.evaluation.oracle_table writes
it from the `dev` records): per section type, the learned policy to follow there.

A model file: an .npz holding only a JSON header, format `nauts_drake.learned_oracle_table`,
version 1, with `suite` (`dev` only: a table claiming another suite is refused when written and
when read, since `test` stays unseen until it runs), `generator_version`, `records` (the folder
it was written from), `model_set`, `models` (policy -> the sha256 prefix of the model file its
rows ran, as the records name it), `choices` (section type -> policy), `default`, `pairs` (how
many per policy) and `cells` (type -> policy -> [crossed, entered, median pace s/m]).
"""

from __future__ import annotations

import dataclasses as dc
import json
import math
from pathlib import Path

import numpy as np

from nauts_drake.io import AtomicWriteBytes, NpzBytes, ReadModelNpz, UserInputError
from nauts_drake.spec.controllers import POLICY_NAMES

FORMAT = "nauts_drake.learned_oracle_table"
VERSION = 1
TABLE_SUITE = "dev"
"""The one suite a learned oracle's table may come from (`test` stays unseen until it runs)."""
POLICIES = POLICY_NAMES


class OracleTableError(UserInputError):
    """A learned oracle's table that cannot be written from these records, or read."""


@dc.dataclass
class LearnedOracleTable:
    suite: str
    generator_version: int
    records: str
    model_set: str
    models: dict[str, str]
    """Policy -> the digest of the model file its `dev` rows ran (records' `models`)."""
    choices: dict[str, str]
    """Section type -> the policy followed there."""
    default: str
    """The policy on a type the table does not name (the best mean score alone)."""
    pairs: int
    cells: dict[str, dict[str, list[float]]]
    """Type -> policy -> [crossed, entered, median pace (s/m, NaN without a crossing)]."""

    def Choice(self, section_type: str) -> str:
        return self.choices.get(section_type, self.default)


def WriteLearnedOracleTable(path: str | Path, table: LearnedOracleTable) -> None:
    """Writes the table atomically (format and version set here)."""
    if table.suite != TABLE_SUITE:
        raise OracleTableError(f"{path}: a learned oracle's table comes from `{TABLE_SUITE}` "
                               f"only, not `{table.suite}`")
    header = {"format": FORMAT, "version": VERSION, **dc.asdict(table)}
    header["cells"] = {t: {p: [c[0], c[1], None if math.isnan(c[2]) else c[2]]
                           for p, c in by_policy.items()} for t, by_policy in table.cells.items()}
    AtomicWriteBytes(path, NpzBytes({"header": np.array(json.dumps(header))}))


def ReadLearnedOracleTable(path: str | Path) -> LearnedOracleTable:
    """The table in `path`; refused (naming the file) unless it was written from `dev`."""
    header, _ = ReadModelNpz(path, FORMAT, VERSION, error=OracleTableError)
    fields = [f.name for f in dc.fields(LearnedOracleTable)]
    missing = [name for name in fields if name not in header]
    if missing:
        raise OracleTableError(f"{path}: incomplete learned oracle table (no "
                               f"{', '.join(missing)})")
    if header["suite"] != TABLE_SUITE:
        raise OracleTableError(f"{path}: the table was written from suite "
                               f"`{header['suite']}`; a learned oracle follows a table from "
                               f"`{TABLE_SUITE}` only (`test` stays unseen until it runs)")
    unknown = sorted({*header["choices"].values(), header["default"]} - set(POLICIES))
    if unknown:
        raise OracleTableError(f"{path}: the table names policies {unknown}, not among "
                               f"{', '.join(POLICIES)}")
    table = LearnedOracleTable(**{name: header[name] for name in fields})
    table.cells = {t: {p: [c[0], c[1], math.nan if c[2] is None else c[2]]
                       for p, c in by_policy.items()} for t, by_policy in table.cells.items()}
    return table
