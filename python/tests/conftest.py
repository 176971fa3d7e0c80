"""Shared fixtures of the module's tests: the shipped data, the demcal executable, and values of
the records read by h5dump (hdf5-tools), a reader independent of demcal's."""

import os
import pathlib
import re
import subprocess

import pytest

DATA = pathlib.Path(os.environ.get("DEMCAL_DATA_DIR", pathlib.Path(__file__).parents[2] / "data"))


@pytest.fixture
def data_dir():
    return DATA


@pytest.fixture
def demcal_exe():
    exe = os.environ.get("DEMCAL_EXE")
    assert exe and os.access(exe, os.X_OK), "DEMCAL_EXE must name the demcal executable (ctest sets it)"
    return exe


def h5dump(args):
    """h5dump's output for the arguments (hdf5-tools, scripts/install-deps)."""
    return subprocess.run(["h5dump", *args], check=True, capture_output=True, text=True).stdout


def h5dump_values(path, dataset):
    """The values of a 1-D double dataset, printed by h5dump in 17 significant digits."""
    text = h5dump(["-m", "%.17g", "-y", "-w0", "-d", dataset, str(path)])
    body = text.split("DATA {", 1)[1].split("}", 1)[0]
    return [float(v) for v in body.replace("\n", " ").split(",") if v.strip()]


def h5dump_string_attribute(path, attribute):
    text = h5dump(["-a", attribute, str(path)])
    return re.search(r'\(0\): "(.*)"', text).group(1)


def h5dump_groups(path, group):
    """Names of the groups directly in `group`."""
    text = h5dump(["-H", "-g", group, str(path)])
    depth = re.search(r'^( *)GROUP "' + re.escape(group) + '"', text, re.M).group(1)
    inner = " " * (len(depth) + 3)
    return re.findall(r"^" + inner + r'GROUP "([^"]+)"', text, re.M)
