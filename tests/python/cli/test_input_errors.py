"""Bad input found anywhere (an option, a data file, a check in the C++ core) exits 2 with one
line naming it, never 1 'internal error'."""

import pytest

from ctrkit.cli.main import main


def one_error_line(capsys, *args):
    status = main(list(args))
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 2 and len(err) == 1 and err[0].startswith("ctrkit: error: "), (status, err)
    return err[0]


@pytest.mark.parametrize("command", ["stability", "workspace"])
def test_a_negative_seed_is_bad_input(capsys, command, tmp_path):
    line = one_error_line(capsys, command, "twotube", "--seed=-1", "-o", str(tmp_path / "out.png"))
    assert "--seed must be a whole number in [0, 2^64), got -1" in line
