"""Outputs are written atomically (jaxship.atomic): a write that fails part-way leaves the
previous file whole and no temporary behind."""

import os
from pathlib import Path

import pytest

from jaxship import atomic


def test_a_failed_figure_write_keeps_the_previous_figure(tmp_path, monkeypatch):
    from jaxship.plots import style

    target = tmp_path / "fig.png"
    target.write_bytes(b"previous figure")
    fig, _ax = style.subplots()

    def disk_full(path, *args, **kw):
        Path(path).write_bytes(b"half a PNG")
        raise OSError("No space left on device")

    monkeypatch.setattr(fig, "savefig", disk_full)
    with pytest.raises(OSError, match="No space"):
        style.save(fig, target)
    assert target.read_bytes() == b"previous figure"
    assert os.listdir(tmp_path) == ["fig.png"]


def test_a_figure_is_written_in_the_format_its_name_asks_for(tmp_path):
    from jaxship.plots import style

    fig, ax = style.subplots()
    ax.plot([0, 1], [0, 1])
    assert style.save(fig, tmp_path / "a.png", colours=16).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert style.save(fig, tmp_path / "a.pdf").read_bytes()[:5] == b"%PDF-"
    assert sorted(os.listdir(tmp_path)) == ["a.pdf", "a.png"]


def test_a_failed_json_write_keeps_the_previous_file(tmp_path):
    path = tmp_path / "metrics.json"
    path.write_text('{"old": 1}\n')
    with pytest.raises(TypeError):
        atomic.write_json(path, {"not serialisable": object()})
    assert path.read_text() == '{"old": 1}\n'
    assert atomic.write_json(path, {"new": 2}).read_text() == '{\n "new": 2\n}\n'
    assert os.listdir(tmp_path) == ["metrics.json"]
