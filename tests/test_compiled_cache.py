"""Numba's cache folder follows the source of every compiled module (sphbench.compiled_cache)."""

import os
import shutil

import pytest

from sphbench import compiled_cache
from sphbench.identity import PACKAGE


def test_an_edit_to_any_compiled_module_moves_the_cache(tmp_path):
    copies = [tmp_path / name for name in compiled_cache.COMPILED]
    for name, copy in zip(compiled_cache.COMPILED, copies):
        copy.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(PACKAGE / name, copy)
    before = compiled_cache.cache_dir(copies)
    assert before == compiled_cache.cache_dir()  # same sources, same folder
    with open(tmp_path / "solvers/reference/neighbors.py", "a") as f:
        f.write("\n# an edit in a callee of physics.py\n")
    assert compiled_cache.cache_dir(copies) != before


@pytest.mark.skipif(bool(os.environ.get("NUMBA_CACHE_DIR")), reason="NUMBA_CACHE_DIR is set: the user's choice")
def test_numba_uses_it():
    from numba.core import config

    assert config.CACHE_DIR == str(compiled_cache.cache_dir())
