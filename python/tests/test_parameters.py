"""demcal.load_parameters against the file's text read by Python's own TOML reader."""

import tomllib

import pytest

import demcal


def expected_from_toml(path):
    """name -> (value, std_error or None), by the naming of docs/parameter-file.md."""
    doc = tomllib.loads(path.read_text())
    out = {}
    for name, entry in doc["isotropic"].items():
        out[name] = entry
    for quantity, table in doc["anisotropy"].items():
        for coefficient, entry in table.items():
            if coefficient != "form":
                out[quantity + "." + coefficient] = entry
    for name, entry in doc.get("jamming", {}).items():
        if name == "branches":
            for branch, e in entry.items():
                out["nu_c." + branch] = e
        elif name != "law":
            out["jamming." + name] = entry
    return {k: (v["value"], v.get("std_error")) for k, v in out.items()}


def test_values_and_errors_are_the_file_text(data_dir):
    path = data_dir / "paper-parameters.toml"
    params = demcal.load_parameters(str(path))
    expected = expected_from_toml(path)
    assert len(expected) > 20
    assert params.values == {k: v for k, (v, _) in expected.items()}
    assert params.errors == {k: e for k, (_, e) in expected.items() if e is not None}
    assert params.fixed == ["C0"]
    assert params.bounds["C0"] == (4.0, 8.0)


def test_bad_parameter_file_is_demcal_error_naming_file_and_key(tmp_path, data_dir):
    text = (data_dir / "paper-parameters.toml").read_text()
    bad = tmp_path / "bad-params.toml"
    bad.write_text(text.replace("alpha = { value = ", "alpha = { value = -"))
    with pytest.raises(demcal.Error) as info:
        demcal.load_parameters(str(bad))
    assert "bad-params.toml" in str(info.value) and "alpha" in str(info.value)
    with pytest.raises(demcal.Error, match="absent.toml"):
        demcal.load_parameters(str(tmp_path / "absent.toml"))
