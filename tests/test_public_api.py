"""The public API: a small sorted ``__all__``, names loaded on first use, no shadowing."""

from __future__ import annotations

import importlib
import pkgutil
import subprocess
import sys
import types

import pytest

import tetherdeploy


def test_all_is_sorted_and_every_name_resolves():
    assert tetherdeploy.__all__ == sorted(tetherdeploy.__all__)
    for name in tetherdeploy.__all__:
        assert getattr(tetherdeploy, name) is not None, name
    for name in ("make_executor", "write_figures", "Model", "InitialConditions",
                 "simulate", "Trajectory", "optimize"):
        assert name in tetherdeploy.__all__
    # Validators and tolerance constants are not the API.
    for name in ("check_t_end", "LENGTH_TOLERANCE", "SPIN_RATE_TOLERANCE", "deploy", "fly",
                 "Flight", "prepare", "plant"):
        assert name not in tetherdeploy.__all__
        assert not hasattr(tetherdeploy, name)


def test_each_name_is_its_modules_object():
    for name, module in tetherdeploy._EXPORTS.items():
        assert getattr(tetherdeploy, name) is getattr(importlib.import_module(module), name)


def test_no_module_is_shadowed_by_a_function():
    """``import tetherdeploy.X as m`` gives the module X for every module of the package."""
    for info in pkgutil.iter_modules(tetherdeploy.__path__):
        module = importlib.import_module(f"tetherdeploy.{info.name}")
        assert info.name not in tetherdeploy.__all__, info.name
        assert getattr(tetherdeploy, info.name) is module
    import tetherdeploy.feedforward as m

    assert isinstance(m, types.ModuleType) and callable(m.design)
    import tetherdeploy.simulation as sim

    assert isinstance(sim, types.ModuleType) and callable(sim.simulate)
    # design() is a function and only that: no module of that name can replace it.
    with pytest.raises(ModuleNotFoundError, match="tetherdeploy.design"):
        importlib.import_module("tetherdeploy.design")
    assert isinstance(tetherdeploy.design, types.FunctionType)


def test_import_is_light():
    """``import tetherdeploy`` loads none of the study libraries until a name is used
    (nor Numba, whose cache directory is set just before the core is first imported)."""
    code = ("import sys, tetherdeploy; "
            "print(sorted(m for m in ('xarray', 'dask', 'matplotlib', 'h5netcdf', 'tqdm', "
            "'numba', 'numpy') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "[]"
