"""demcal from Python: the records reader, parameter files and the material-point driver.

Everything here is the C++ libraries' own code (the extension module demcal._demcal); this
package only re-exports it. docs/python.md describes the API.
"""

from demcal._demcal import (  # noqa: F401  (re-exported)
    Error,
    Parameters,
    Run,
    Snapshot,
    Test,
    load_parameters,
    predict,
    read_run,
)

__all__ = [
    "Error",
    "Parameters",
    "Run",
    "Snapshot",
    "Test",
    "load_parameters",
    "predict",
    "read_run",
]
