"""The compiled-kernel cache: where it lives, its fallbacks, and the compile notice."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import textwrap

import pytest

import tetherdeploy
from tetherdeploy import compile_cache

_PROBE = (
    "import json, numba, tetherdeploy.compile_cache as c; d = c.cache_dir(); "
    "print(json.dumps({'numba': numba.config.CACHE_DIR, **d}))"
)


def _probe(env_updates, code=_PROBE, cwd=None):
    env = {k: v for k, v in os.environ.items()
           if k not in ("NUMBA_CACHE_DIR", compile_cache.OVERRIDE)}
    env.update(env_updates)
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                          text=True, timeout=120, cwd=cwd)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_default_cache_dir_is_per_user_and_per_version(tmp_path):
    # platformdirs follows XDG_CACHE_HOME on Linux; elsewhere it has its own rule.
    got = _probe({"XDG_CACHE_HOME": str(tmp_path)})
    assert got["source"] == "default" and got["writable"]
    if sys.platform.startswith("linux"):
        assert got["numba"] == str(tmp_path / "tetherdeploy" / tetherdeploy.__version__)
    assert os.path.basename(got["numba"]) == tetherdeploy.__version__
    assert got["numba"] == got["directory"]


def test_tetherdeploy_cache_dir_overrides_everything(tmp_path):
    mine = tmp_path / "mine"
    got = _probe({compile_cache.OVERRIDE: str(mine), "NUMBA_CACHE_DIR": str(tmp_path / "nb")})
    assert got["numba"] == str(mine) and got["source"] == compile_cache.OVERRIDE
    assert mine.is_dir()


def test_a_users_numba_cache_dir_is_kept(tmp_path):
    got = _probe({"NUMBA_CACHE_DIR": str(tmp_path / "nb"), "XDG_CACHE_HOME": str(tmp_path)})
    assert got["numba"] == str(tmp_path / "nb") and got["source"] == "NUMBA_CACHE_DIR"


def test_importing_a_core_module_configures_the_cache_and_the_package_stays_light(tmp_path):
    # The hook of tetherdeploy/__init__.py runs configure() before the core imports Numba;
    # the core itself imports nothing of compile_cache.
    code = ("import json, sys, tetherdeploy; light = 'numba' not in sys.modules; "
            "import tetherdeploy.core.models.elastic, numba; "
            "print(json.dumps({'light': light, 'numba': numba.config.CACHE_DIR, "
            "'hook_left': any(getattr(f, '__name__', '') == '_ConfigureCacheFirst' "
            "for f in sys.meta_path), "
            "'configured': 'tetherdeploy.compile_cache' in sys.modules}))")
    got = _probe({compile_cache.OVERRIDE: str(tmp_path / "c")}, code)
    assert got == {"light": True, "numba": str(tmp_path / "c"), "hook_left": False,
                   "configured": True}


def test_numba_imported_first_still_gets_the_directory(tmp_path):
    got = _probe({compile_cache.OVERRIDE: str(tmp_path / "c")}, "import numba; " + _PROBE)
    assert got["numba"] == str(tmp_path / "c")


def test_unwritable_cache_dir_falls_back_and_still_caches(tmp_path):
    # A path below a regular file cannot be created (even by root, unlike chmod 0o500).
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    model = tmp_path / "toy_model.py"
    model.write_text(textwrap.dedent("""
        import numba

        @numba.njit(cache=True)
        def twice(x):
            return 2.0 * x
    """))
    code = (f"import sys; sys.path.insert(0, {str(tmp_path)!r}); import tetherdeploy.core; "
            "import toy_model; assert toy_model.twice(2.0) == 4.0; " + _PROBE)
    got = _probe({compile_cache.OVERRIDE: str(blocker / "cache")}, code)
    assert not got["writable"]
    assert got["numba"] == ""  # Numba's own locations (next to the source, here)
    assert list((tmp_path / "__pycache__").glob("toy_model.twice-*.nbi"))


def test_last_locator_caches_in_a_private_temporary_folder(tmp_path):
    from numba.core import caching

    compile_cache.configure()
    last = caching.CacheImpl._locator_classes[-1]
    assert getattr(last, "_tetherdeploy", False)
    assert sum(getattr(c, "_tetherdeploy", False)
               for c in caching.CacheImpl._locator_classes) == 1

    def f(x):
        return x

    locator = last.from_function(f, __file__)
    assert locator is not None
    assert os.path.basename(last._folder).startswith("tetherdeploy-numba-")
    assert locator.get_cache_path().startswith(last._folder)


def test_is_cached_reads_the_index(tmp_path):
    # A toy cached function in a fresh cache dir: a miss, then a hit in a new process.
    (tmp_path / "toy_kernel.py").write_text(textwrap.dedent("""
        import numba

        @numba.njit(cache=True)
        def add(x, y):
            return x + y
    """))
    code = textwrap.dedent(f"""
        import json, sys
        sys.path.insert(0, {str(tmp_path)!r})
        from tetherdeploy.compile_cache import is_cached
        import toy_kernel
        before = is_cached(toy_kernel.add)
        toy_kernel.add(1.0, 2.0)
        print(json.dumps({{"before": before, "after": is_cached(toy_kernel.add)}}))
    """)
    env = {compile_cache.OVERRIDE: str(tmp_path / "cache")}
    assert _probe(env, code) == {"before": False, "after": True}
    assert _probe(env, code) == {"before": True, "after": True}


def _kernel_with_a_helper(tmp_path, factor: float) -> None:
    """A cached kernel in ``kern.py`` that inlines a helper of ``helpers.py``."""
    (tmp_path / "helpers.py").write_text(textwrap.dedent(f"""
        import numba

        @numba.njit(inline="always")
        def scale(x):
            return {factor!r} * x
    """))
    (tmp_path / "kern.py").write_text(textwrap.dedent("""
        import numba
        from helpers import scale

        @numba.njit(cache=True)
        def run(x):
            return scale(x) + 1.0
    """))


@pytest.mark.parametrize("stamped", [True, False])
def test_editing_a_helper_in_another_file_rebuilds_a_cached_kernel(tmp_path, stamped):
    # The tree of kern.py stamped (as tetherdeploy/core is): the edit of helpers.py
    # rebuilds run(); not stamped (Numba alone), the stale machine code would be loaded.
    code = textwrap.dedent(f"""
        import json, sys
        sys.path.insert(0, {str(tmp_path)!r})
        from tetherdeploy import compile_cache
        if {stamped!r}:
            compile_cache.STAMPED_TREES.append({str(tmp_path)!r})
        compile_cache.configure()  # what importing the core does first
        import kern
        print(json.dumps(kern.run(1.0)))
    """)
    # no .pyc: a helper rewritten within the same second at the same size would load
    # Python's stale bytecode
    env = {compile_cache.OVERRIDE: str(tmp_path / "cache"), "PYTHONDONTWRITEBYTECODE": "1"}
    _kernel_with_a_helper(tmp_path, 2.0)
    assert _probe(env, code) == 3.0
    assert _probe(env, code) == 3.0  # from the cache
    _kernel_with_a_helper(tmp_path, 5.0)  # kern.py itself is rewritten unchanged
    assert _probe(env, code) == (6.0 if stamped else 3.0)


def test_the_core_is_a_stamped_tree():
    from tetherdeploy.core.models import beads

    stamp = compile_cache._tree_stamp(beads.__file__)
    names = {name for name, _ in stamp}
    assert {"integrate.py", os.path.join("models", "elastic_reel.py"),
            os.path.join("models", "beads.py")} <= names
    assert compile_cache._tree_stamp(json.__file__) is None


def test_compile_plan_on_an_empty_cache_names_the_kernels(tmp_path):
    code = ("import json; from tetherdeploy.compile_cache import compile_plan; "
            "p = compile_plan(models=['elastic', 'nonsense']); "
            "q = compile_plan(law=False, models=['rigid'], closed_loop=True); "
            "print(json.dumps([p.kernels, p.seconds, p.describe(), q.kernels]))")
    kernels, seconds, words, closed = _probe({compile_cache.OVERRIDE: str(tmp_path)}, code)
    assert kernels == ["law", "elastic"] and seconds > 10
    assert words == "the deployment law and the elastic model"
    assert closed == ["rigid closed loop"]


def test_specialised_kernel_goes_to_the_cache_dir_without_generated_files(tmp_path):
    # The specialised kernels are copies of the template, cached under integrate.py.
    code = ("import json, numba; from tetherdeploy.core import integrate; "
            "from tetherdeploy.core.models import rigid; "
            "k = integrate._specialise(rigid.MODEL.rhs, rigid.MODEL.monitor); "
            "print(json.dumps({'path': k._cache._cache_path, "
            "'file': k.py_func.__code__.co_filename}))")
    got = _probe({compile_cache.OVERRIDE: str(tmp_path)}, code)
    assert got["path"].startswith(str(tmp_path))
    assert got["file"] == os.path.abspath(os.path.join(
        os.path.dirname(compile_cache.__file__), "core", "integrate.py"))


def _cli(args, cache):
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env[compile_cache.OVERRIDE] = str(cache)
    return subprocess.run([sys.executable, "-m", "tetherdeploy", *args], env=env,
                          capture_output=True, text=True, timeout=600)


def test_no_compile_notice_before_bad_input_or_for_scenario(tmp_path):
    bad = _cli(["design", "--set", "nonsense.key=1"], tmp_path)
    assert bad.returncode == 2 and "compiling" not in bad.stderr
    assert bad.stderr.count("\n") == 1
    plain = _cli(["scenario"], tmp_path)
    assert plain.returncode == 0 and "compiling" not in plain.stderr


@pytest.mark.slow
def test_compile_notice_once_on_a_cold_cache_and_not_on_a_warm_one(tmp_path):
    cold = _cli(["design"], tmp_path)
    assert cold.returncode in (0, 1), cold.stderr
    assert cold.stderr.count("compiling") == 1
    assert "compiling the deployment law for the first run on this machine, about" in cold.stderr
    assert str(tmp_path) in cold.stderr
    warm = _cli(["design"], tmp_path)
    assert warm.returncode == cold.returncode and "compiling" not in warm.stderr


def test_background_compile_can_be_switched_off(monkeypatch):
    monkeypatch.setenv(compile_cache.BACKGROUND, "0")
    assert compile_cache.compile_in_background(["elastic"]) == ()
    from tetherdeploy.core.models import elastic

    compile_cache.wait_for_background(elastic.MODEL.rhs)  # nothing running: returns


def test_starting_a_background_compile_sets_the_cores_waiter(monkeypatch):
    # The core waits for a child through its own hook, which compile_cache sets.
    from tetherdeploy.core import background

    monkeypatch.setattr(background, "_waiter", [])
    monkeypatch.setenv(compile_cache.BACKGROUND, "1")
    monkeypatch.setattr(compile_cache, "_cpus", lambda: 2)
    if not compile_cache.cache_dir()["writable"]:
        pytest.skip("no writable cache directory: nothing starts in the background")
    assert compile_cache.compile_in_background([]) == ()
    assert background._waiter == [compile_cache.wait_for_background]
    seen = []
    monkeypatch.setattr(background, "_waiter", [seen.append])
    background.wait_for("rhs")
    assert seen == ["rhs"]


def test_kernels_compiled_side_by_side_never_swap_their_code(tmp_path):
    """Process a saves its kernel's entry and is preempted before its code is written;
    process b, which read the index before a wrote it, saves another kernel. Numba
    numbers both data files 1, so b's key names a's code. Named after their keys, the
    data files cannot be swapped: a's entry is lost from the index (a recompile), and no
    key ever loads another kernel's code."""
    from numba.core.caching import IndexDataCacheFile

    from tetherdeploy.core.integrate import _KeyedDataFiles

    def race(cls):
        folder = tmp_path / cls.__name__
        folder.mkdir()
        a = cls(str(folder), "kernel", "stamp")
        b = cls(str(folder), "kernel", "stamp")
        stale = b._load_index()  # b reads the (empty) index first
        deferred = []
        a._save_data = lambda name, data: deferred.append((name, data))  # preempted
        a.save(("elastic",), "elastic code")
        b._load_index = lambda: dict(stale)
        b.save(("cartesian",), "cartesian code")
        del b._load_index
        for name, data in deferred:  # a resumes and writes its code
            IndexDataCacheFile._save_data(a, name, data)
        return b.load(("elastic",)), b.load(("cartesian",))

    assert race(IndexDataCacheFile)[1] == "elastic code"  # Numba's own: swapped
    elastic, cartesian = race(_KeyedDataFiles)
    assert cartesian == "cartesian code"
    assert elastic in (None, "elastic code")  # lost from the index: recompiled


_TWO_MODELS = '''
import numba
import numpy as np


@numba.njit(cache=True)
def double(t, y, out):
    out[:] = 2.0 * y


@numba.njit(cache=True)
def triple(t, y, out):
    out[:] = 3.0 * y


@numba.njit(cache=True)
def monitor(t, y):
    return y[0]


def template(y):
    out = np.empty_like(y)
    rhs(0.0, y, out)
    return out + monitor(0.0, y)
'''


def test_kernels_compiled_in_two_processes_load_side_by_side(tmp_path):
    """Two specialisations of one template, each compiled first thing in its own process
    (so both get Numba's first unique id), then loaded into one process: each must be its
    own machine code. With one qualified name their symbols were the same and the second
    kernel, loaded beside the first, crashed ("NRT_adapt_ndarray_to_python: descr is
    NULL", seen in ``compare`` after two commands had compiled the elastic and the reel
    model's kernels)."""
    (tmp_path / "two_models.py").write_text(_TWO_MODELS)
    env = {compile_cache.OVERRIDE: str(tmp_path / "cache")}
    head = (f"import sys; sys.path.insert(0, {str(tmp_path)!r}); import numpy as np; "
            "from tetherdeploy.core.integrate import specialise; import two_models as m; ")

    def kernel(rhs):
        return f"specialise(m.template, m.{rhs}, m.monitor)(np.arange(1.0, 4.0)).tolist()"

    for rhs in ("double", "triple"):  # each in a fresh process
        _probe(env, head + f"import json; print(json.dumps({kernel(rhs)}))")
    both = _probe(env, head + f"import json; print(json.dumps([{kernel('double')}, "
                  f"{kernel('triple')}]))")
    assert both == [[3.0, 5.0, 7.0], [4.0, 7.0, 10.0]]
    # The invariant itself: no two kernels in the cache share the template's symbol.
    symbols = [set(re.findall(rb"_ZN10two_models\w*template\w*?B2v\d+", f.read_bytes()))
               for f in (tmp_path / "cache").rglob("two_models.template*.nbc")]
    assert len(symbols) == 2 and all(symbols) and not symbols[0] & symbols[1], symbols
