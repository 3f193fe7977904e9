"""The evaluation: the paper's Table 1 study over a dataset folder, and its measures.

>>> from thermal_vpr.eval import Study
>>> result = Study("data/synth", "synth_evening", ["synth_morning", "synth_afternoon"],
...                ["minmax", "clahe"], train_sequences=["synth_morning"]).run()
>>> print(result.table())
"""

from __future__ import annotations

from typing import Any, Dict, Iterator, List, Sequence

import numpy as np

from ._native import Study, StudyResult, pr_curve, recall_at_n

__all__ = ["Study", "StudyResult", "Table", "pr_curve", "recall_at_n"]


class Table:
    """A small column table (no pandas needed): ``table["recall@1"]`` is a column (a NumPy
    array for numbers, a list for text), ``len(table)`` the number of rows, iteration gives
    one dict per row, ``to_markdown()`` renders it, and ``to_pandas()`` converts it where
    pandas is installed."""

    def __init__(self, columns: Sequence[str], rows: Sequence[Sequence[Any]]) -> None:
        self.columns: List[str] = list(columns)
        self.rows: List[tuple] = [tuple(r) for r in rows]
        for r in self.rows:
            if len(r) != len(self.columns):
                raise ValueError(f"a row has {len(r)} values for {len(self.columns)} columns")

    @classmethod
    def from_study(cls, result: Dict[str, Any]) -> "Table":
        """One row per preprocessor of a study's result dict (``StudyResult.to_dict()``):
        label, spec, recall@N within the first radius, the PR curve's AUC there, and APCE
        (NaN for rows without it)."""
        rows_in = result["rows"]
        ns: List[int] = []
        if rows_in and rows_in[0]["radii"]:
            ns = list(rows_in[0]["radii"][0]["recall"]["n"])
        columns = ["label", "spec"] + [f"recall@{n}" for n in ns] + ["auc", "apce"]
        rows = []
        for r in rows_in:
            main = r["radii"][0] if r["radii"] else None
            recall = list(main["recall"]["recall"]) if main else [float("nan")] * len(ns)
            auc = main["pr"]["auc"] if main else float("nan")
            apce = r["apce"]["value"] if r.get("apce") else float("nan")
            rows.append([r["label"], r["spec"], *recall, auc, apce])
        return cls(columns, rows)

    def __len__(self) -> int:
        return len(self.rows)

    def __iter__(self) -> Iterator[Dict[str, Any]]:
        for r in self.rows:
            yield dict(zip(self.columns, r))

    def __getitem__(self, column: str):
        try:
            i = self.columns.index(column)
        except ValueError:
            raise KeyError(column) from None
        values = [r[i] for r in self.rows]
        if all(isinstance(v, (int, float)) for v in values):
            return np.asarray(values, dtype=np.float64)
        return values

    def to_markdown(self) -> str:
        """The table as Markdown (numbers with three decimals)."""

        def cell(v: Any) -> str:
            return f"{v:.3f}" if isinstance(v, float) else str(v)

        lines = ["| " + " | ".join(self.columns) + " |",
                 "|" + "|".join("---" for _ in self.columns) + "|"]
        lines += ["| " + " | ".join(cell(v) for v in r) + " |" for r in self.rows]
        return "\n".join(lines)

    def to_pandas(self):
        """A ``pandas.DataFrame`` of the table (needs pandas)."""
        import pandas as pd

        return pd.DataFrame(self.rows, columns=self.columns)

    def __str__(self) -> str:
        return self.to_markdown()

    def __repr__(self) -> str:
        return f"Table({len(self.rows)} rows: {', '.join(self.columns)})"
