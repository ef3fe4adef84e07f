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
    roughness_sweep,
    run_accuracy,
)
from .methods import ACCURACY_METHODS, METHOD_NAMES, AccuracyMethod, Method, default_methods
from .report import (
    Summary,
    headline_table,
    markdown_table,
    pareto,
    plot,
    plot_sweep,
    summarise,
    write_csv,
)

__all__ = [
    "ACCURACY_METHODS",
    "METHOD_NAMES",
    "ROUGHNESS",
    "AccuracyMethod",
    "Method",
    "Reference",
    "Row",
    "Summary",
    "accuracy_scene",
    "default_methods",
    "direction_pass",
    "headline_table",
    "markdown_table",
    "measure",
    "pareto",
    "plot",
    "plot_sweep",
    "references",
    "roughness_sweep",
    "run_accuracy",
    "summarise",
    "write_csv",
]
