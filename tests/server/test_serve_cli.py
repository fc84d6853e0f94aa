"""``graphwrit3r serve`` fails clearly (non-zero, one readable line) when it cannot load a model."""

from __future__ import annotations

import argparse

import pytest

from graphwrit3r.cli_output import EXIT_BAD_INPUT
from graphwrit3r.server import serve_cli


def _args(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    serve_cli.add_arguments(parser)
    return parser.parse_args(list(argv))


@pytest.mark.parametrize("which", ["missing", "empty"])
def test_unloadable_model_exits_non_zero_with_a_message(tmp_path, capsys, which):
    model_dir = tmp_path / which
    if which == "empty":
        model_dir.mkdir()
    code = serve_cli.run(_args("--model", str(model_dir), "--data-dir", str(tmp_path / "data")))
    err = capsys.readouterr().err
    assert code == EXIT_BAD_INPUT
    assert "cannot load model directory" in err and "--model DIR" in err


def test_bad_settings_exit_2(tmp_path, capsys):
    assert serve_cli.run(_args("--config", str(tmp_path / "nope.toml"))) == 2
    assert "bad settings" in capsys.readouterr().err
    assert serve_cli.run(_args("--port", "70000")) == 2


def test_cli_lists_the_serve_options():
    args = _args("--api-key", "a", "--api-key", "b", "--cors-origin", "*", "--port", "9")
    assert args.api_keys == ["a", "b"] and args.cors_origins == ["*"] and args.port == 9
