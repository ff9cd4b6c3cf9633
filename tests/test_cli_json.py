"""Every `tbbm ... --json` output parses as JSON (numpy scalars such as np.bool_ used to crash
json.dumps: `tbbm verify beam-vibration --json` raised TypeError on every engine)."""
from __future__ import annotations

import json

import numpy as np
import pytest

from tbbm.cli import main as cli

from tbbm.hosts import yade as yade_engine
from tbbm.harness.output import json_text
from tbbm.studies import uniaxial as u
_yade, _why = yade_engine.plugin_available()


def _last_json_line(capsys):
    out = capsys.readouterr().out.strip().splitlines()
    assert out, "no output"
    return json.loads(out[-1])


def test_json_text_turns_numpy_values_into_json():
    value = {"ok": np.bool_(True), "n": np.int64(3), "x": np.float32(0.5), "a": np.arange(3), "inf": float("inf")}
    assert json.loads(json_text(value)) == {"ok": True, "n": 3, "x": 0.5, "a": [0, 1, 2], "inf": "inf"}


@pytest.mark.parametrize("case", ["beam-static", "beam-vibration", "single-bond"])
def test_verify_json_parses_reference(case, capsys):
    status = cli.main(["verify", case, "--engine", "reference", "--json"])
    data = _last_json_line(capsys)
    rows = data if isinstance(data, list) else [data]
    assert rows and all(r["pass"] is True for r in rows) and status == 0


@pytest.mark.yade
@pytest.mark.skipif(not _yade, reason=_why or "YADE plugin not built")
def test_verify_json_parses_yade(capsys):
    status = cli.main(["verify", "beam-vibration", "--engine", "yade", "--json"])
    data = _last_json_line(capsys)
    assert data["pass"] is True and status == 0


@pytest.mark.yade
@pytest.mark.skipif(not u.plugin_built(), reason="TBBM YADE plugin not built (make -C yade_plugin)")
def test_uniaxial_json_parses(tmp_path, capsys):
    cli.main(["uniaxial", "--case", "48", "--size", "tiny", "--engine", "yade", "--threads", "1", "--max-strain", "0.0004",
              "--out", str(tmp_path / "u"), "--json"])
    data = _last_json_line(capsys)
    assert data["fc_mpa"] > 0 and data["particles"] > 0
