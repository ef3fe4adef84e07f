"""How wrong is each rough-reflection method, and how fast: measured against the GGX ground
truth (docs/accuracy.md defines the lobe). `methods` lists what is measured, `measure`
runs it, `report` writes the table, CSV and plot.
"""

from .measure import (
    ROUGHNESS,
    Reference,
    Row,
    accuracy_scene,
    direction_pass,
    measure,
    references,
    run_accuracy,
)
from .methods import ACCURACY_METHODS, METHOD_NAMES, AccuracyMethod, Method, default_methods
from .report import markdown_table, pareto, plot, write_csv

__all__ = [
    "ACCURACY_METHODS",
    "METHOD_NAMES",
    "ROUGHNESS",
    "AccuracyMethod",
    "Method",
    "Reference",
    "Row",
    "accuracy_scene",
    "default_methods",
    "direction_pass",
    "markdown_table",
    "measure",
    "pareto",
    "plot",
    "references",
    "run_accuracy",
    "write_csv",
]
