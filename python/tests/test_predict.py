"""demcal.predict against the CSV `demcal predict` writes for the same path: the same numbers
(the CSV prints the shortest text that reads back to the same double)."""

import csv
import subprocess

import numpy as np
import pytest

import demcal


def cli_predict(exe, params, args, out):
    subprocess.run([exe, "predict", str(params), *args, "-o", str(out)], check=True,
                   capture_output=True)
    with open(out, newline="") as f:
        rows = list(csv.reader(f))
    header, values = rows[0], np.array(rows[1:], dtype=float)
    return {name: values[:, i] for i, name in enumerate(header)}, header


CASES = [
    # simulate_test's path: ISO compression from 0.68 to 0.75.
    (["--path", "iso", "--nu0", "0.68", "--nu-max", "0.75"], ["iso:nu=0.75"], {"nu0": 0.68}),
    # UNI to 0.82 and back (the preset reversal as two segments).
    (["--path", "uni", "--reverse", "--max-increment", "2e-3"], ["uni:nu=0.82", "uni:nu=0.673"],
     {"max_increment": 2e-3}),
    # Segments of each kind of amount; a pair with numbers as direction.
    (["--segment", "iso:nu=0.7", "--segment", "d2:dev=0.3", "--segment", "-0.5,-0.5,1:-0.05",
      "--nu0", "0.66"],
     ["iso:nu=0.7", ("d2", "dev=0.3"), ((-0.5, -0.5, 1.0), -0.05)], {"nu0": 0.66}),
]


@pytest.mark.parametrize("cli_args,path,options", CASES)
def test_same_numbers_as_the_cli(tmp_path, data_dir, demcal_exe, cli_args, path, options):
    params_file = data_dir / "paper-parameters.toml"
    expected, header = cli_predict(demcal_exe, params_file, cli_args, tmp_path / "pred.csv")
    got = demcal.predict(demcal.load_parameters(str(params_file)), path, **options)
    assert list(got) == header
    assert len(got["nu"]) > 10
    for name in header:
        np.testing.assert_array_equal(got[name], expected[name], err_msg=name)


def test_an_off_axis_path_warns_as_the_cli_does(data_dir):
    params = demcal.load_parameters(str(data_dir / "paper-parameters.toml"))
    with pytest.warns(UserWarning, match="not coaxial"):
        demcal.predict(params, ["d3:dev=0.1", "d2:dev=0.1"], nu0=0.75)


def test_a_string_is_a_one_segment_path(data_dir):
    params = demcal.load_parameters(str(data_dir / "paper-parameters.toml"))
    one = demcal.predict(params, "iso:nu=0.75", nu0=0.68)
    assert one["nu"][0] == 0.68 and abs(one["nu"][-1] - 0.75) < 1e-12


@pytest.mark.parametrize(
    "path,options,message",
    [
        (["iso"], {}, "segment 1"),
        (["iso:nu=1.5"], {}, "segment 1"),
        (["sideways:0.1"], {}, "sideways"),
        (["iso:0.1", ("d2", "dev=abc")], {}, "segment 2"),
        ([(1, 2)], {}, "segment 1"),
        ([], {}, "no segment"),
        (["iso:0.1"], {"max_increment": -1.0}, "max_strain_increment"),
    ],
)
def test_bad_path_is_demcal_error(data_dir, path, options, message):
    params = demcal.load_parameters(str(data_dir / "paper-parameters.toml"))
    with pytest.raises(demcal.Error, match=message):
        demcal.predict(params, path, **options)
