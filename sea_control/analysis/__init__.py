"""The paper's metrics and figures, computed once for every caller (simulator, live runs, recordings)."""

from .metrics import (
    Table2Row,
    frequency_response,
    normalised_error,
    rendered_stiffness,
    table2_row,
    windowed_l2,
)

__all__ = [
    "Table2Row",
    "frequency_response",
    "normalised_error",
    "rendered_stiffness",
    "table2_row",
    "windowed_l2",
]
