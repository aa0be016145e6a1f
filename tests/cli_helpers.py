"""Shared by the CLI tests: a command that must fail with the one-line error and exit status 2."""

from factorcap.cli import main


def fails(capsys, argv, match):
    """Run ``factorcap argv``; assert exit 2 and one line ``factorcap: error: ...`` holding ``match``
    (warning lines, ``factorcap: warning: ...``, may come before it). Returns the error line."""
    rc = main(argv)
    lines = capsys.readouterr().err.strip().splitlines()
    err = "\n".join(x for x in lines if not x.startswith("factorcap: warning:"))
    assert rc == 2, err
    assert err.startswith("factorcap: error:") and "\n" not in err and "Traceback" not in err
    assert match in err, err
    return err
