"""The kernel's disk cache is keyed by the whole package's source."""

import importlib
from pathlib import Path

import numba

import quadsmc.jit as jit


def test_cache_dir_follows_the_source(monkeypatch, tmp_path):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    key = jit._source_key()
    assert len(key) == 16
    assert numba.config.CACHE_DIR.endswith(f"numba-{key}") or jit.os.environ.get("NUMBA_CACHE_DIR")
    # an edit of any module changes the key
    pkg = Path(jit.__file__).parent
    copy = tmp_path / "quadsmc"
    for f in pkg.rglob("*.py"):
        dst = copy / f.relative_to(pkg)
        dst.parent.mkdir(parents=True, exist_ok=True)
        dst.write_bytes(f.read_bytes())
    monkeypatch.setattr(jit, "__file__", str(copy / "jit.py"))
    assert jit._source_key() == key
    law = copy / "control" / "smc" / "law.py"
    law.write_text(law.read_text() + "\n#\n")
    assert jit._source_key() != key
    importlib.reload(jit)
