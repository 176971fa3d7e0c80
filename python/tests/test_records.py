"""demcal.read_run against h5dump's reading of the shipped records, and on hostile files."""

import numpy as np
import pytest

import demcal
from conftest import h5dump_groups, h5dump_string_attribute, h5dump_values


@pytest.fixture(scope="module")
def paper():
    from conftest import DATA

    return demcal.read_run(str(DATA / "paper.h5"))


def test_tests_are_those_of_the_file(paper, data_dir):
    names = h5dump_groups(data_dir / "paper.h5", "/tests")
    assert len(names) > 10
    assert sorted(t.name for t in paper.tests) == sorted(names)


def test_series_are_the_file_values_and_units(paper, data_dir):
    path = data_dir / "paper.h5"
    iso = paper.test("iso")
    assert iso.mode == "iso"
    for column in ("nu", "p_star", "time"):
        expected = h5dump_values(path, "/tests/iso/series/" + column)
        got = iso.series[column]
        assert isinstance(got, np.ndarray) and got.dtype == np.float64
        assert len(got) == len(expected)
        # 17 significant digits identify a double: the same bits.
        np.testing.assert_array_equal(got, np.array(expected))
        unit = h5dump_string_attribute(path, "/tests/iso/series/%s/unit" % column)
        assert iso.units[column] == unit
    assert iso.units["time"] == "s" and iso.units["p_star"] == "1"


def test_modes_and_header(paper, data_dir):
    modes = {t.mode for t in paper.tests}
    assert {"prepare", "iso", "uni", "d2", "d3"} <= modes
    assert all(t.name.startswith(t.mode) for t in paper.tests)
    path = data_dir / "paper.h5"
    assert paper.schema_version == 1
    assert paper.demcal_version == h5dump_string_attribute(path, "/demcal_version")
    assert paper.host == h5dump_string_attribute(path, "/host")
    assert paper.start_time == h5dump_string_attribute(path, "/start_time")
    assert "[" in paper.config_text and paper.parameters


def test_snapshots_hold_the_particle_arrays(paper, data_dir):
    iso = paper.test("iso")
    names = h5dump_groups(data_dir / "paper.h5", "/tests/iso/snapshots")
    assert sorted(s.name for s in iso.snapshots) == sorted(names) and names
    snap = iso.snapshots[0]
    radius = h5dump_values(data_dir / "paper.h5", "/tests/iso/snapshots/%s/radius" % snap.name)
    np.testing.assert_array_equal(snap.radius, np.array(radius))
    for name in ("x", "y", "z", "vx", "fx"):
        assert getattr(snap, name).shape == snap.radius.shape
    assert snap.density > 0 and all(length > 0 for length in snap.lengths)


def test_a_missing_test_is_a_key_error(paper):
    with pytest.raises(KeyError):
        paper.test("no such test")


@pytest.mark.parametrize(
    "content",
    [
        b"not an HDF5 file\n",
        # HDF5's signature, then garbage: the reader's forked child meets it, not this process.
        b"\x89HDF\r\n\x1a\n" + bytes(range(256)) * 8,
    ],
)
def test_hostile_file_is_demcal_error_naming_it(tmp_path, content):
    bad = tmp_path / "hostile.h5"
    bad.write_bytes(content)
    with pytest.raises(demcal.Error) as info:
        demcal.read_run(str(bad))
    message = str(info.value)
    assert "hostile.h5" in message and "\n" not in message
    assert isinstance(info.value, ValueError)


def test_truncated_records_are_refused(tmp_path, data_dir):
    whole = (data_dir / "paper.h5").read_bytes()
    bad = tmp_path / "truncated.h5"
    bad.write_bytes(whole[: len(whole) // 3])
    with pytest.raises(demcal.Error, match="truncated.h5"):
        demcal.read_run(str(bad))


def test_missing_file(tmp_path):
    with pytest.raises(demcal.Error, match="absent.h5"):
        demcal.read_run(str(tmp_path / "absent.h5"))
