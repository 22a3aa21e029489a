"""Importing vrender and rendering through the API leave the host process as it was: its
environment, glibc's malloc settings and how numba compiles and loads other functions.
Process-wide tuning is what ``vrender.tune_process()`` (and the ``render`` command) turns on.
"""
import json
import os
import subprocess
import sys

import pytest

#: runs in a fresh process: what the process looks like before and after importing vrender
#: and rendering through the API, and after an explicit tune_process()
PROBE = r"""
import json, os, sys

calls = []

def audit(event, args):
    # CDLL attribute lookups (how a library reaches glibc's mallopt) raise this event
    if event == "ctypes.dlsym" and len(args) > 1 and args[1] == "mallopt":
        calls.append("mallopt")

sys.addaudithook(audit)

from numpy._core import multiarray

advice = []
_set_advice = multiarray._set_madvise_hugepage


def set_advice(enabled):
    advice.append(bool(enabled))
    return _set_advice(enabled)


multiarray._set_madvise_hugepage = set_advice

import numba
from numba.core import codegen, environment
from numba.core.runtime import nrtdynmod


def numba_state():
    return {"unserialize": id(codegen.CPUCodeLibrary.__dict__["_unserialize"]),
            "linking": id(codegen.CPUCodeLibrary._get_module_for_linking),
            "symbols": id(codegen.JitEngine.is_symbol_defined),
            "nrt": id(nrtdynmod.compile_nrt_functions),
            "env": id(environment._rebuild_env)}


@numba.njit(cache=True)
def theirs(x):
    return x * 2 + 1


before_env = dict(os.environ)
before_numba = numba_state()

import vrender

picture = vrender.render(vrender.load("house"), size="64x48")
after = {"environ": dict(os.environ) == before_env,
         "environ_diff": sorted(set(os.environ.items()) ^ set(before_env.items())),
         "numba": numba_state() == before_numba,
         "mallopt": list(calls),
         "theirs": int(theirs(20)),
         "theirs_loader": type(theirs._cache).__module__.split(".")[0],
         "theirs_load_overload_replaced": "load_overload" in vars(theirs._cache),
         "shape": list(picture.shape), "advice": list(advice)}
vrender.tune_process()
vrender.render(vrender.load("house"), size="64x48")
tuned = {"environ": dict(os.environ) == before_env,
         "omp": os.environ.get("OMP_WAIT_POLICY"), "numba": numba_state() == before_numba,
         "mallopt": list(calls), "theirs": int(theirs(20)), "advice": list(advice)}
print(json.dumps({"after": after, "tuned": tuned}))
"""


@pytest.fixture(scope="module")
def probe(tmp_path_factory):
    folder = tmp_path_factory.mktemp("quiet")
    script = folder / "probe.py"
    script.write_text(PROBE)
    # a host whose environment leaves the settings to their defaults, so that a change shows
    env = {k: v for k, v in os.environ.items()
           if k not in ("OMP_WAIT_POLICY", "MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_",
                        "NUMPY_MADVISE_HUGEPAGE")}
    p = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                       timeout=600, cwd=folder, env=env)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout.strip().splitlines()[-1])


def test_importing_and_rendering_leave_the_environment_as_it_was(probe):
    assert probe["after"]["environ"], probe["after"]["environ_diff"]
    assert probe["after"]["shape"] == [48, 64, 4]


def test_importing_and_rendering_leave_malloc_s_settings_as_they_were(probe):
    assert probe["after"]["mallopt"] == []


def test_importing_and_rendering_change_nothing_in_how_numba_loads_other_functions(probe):
    after = probe["after"]
    assert after["numba"]
    assert after["theirs"] == 41
    assert after["theirs_loader"] == "numba"
    assert not after["theirs_load_overload_replaced"]


def test_importing_and_rendering_leave_numpy_s_page_advice_as_it_was(probe):
    assert probe["after"]["advice"] == []


def test_tune_process_is_what_changes_the_process(probe):
    """The probe can see a change: tune_process sets the OpenMP wait policy (unless set),
    malloc's thresholds and numba's loading replacements, and a render of a new scene then
    turns numpy's huge-page advice off for the scene's own data, and back on."""
    tuned = probe["tuned"]
    assert not tuned["environ"] and tuned["omp"] == "PASSIVE"
    assert tuned["mallopt"] == ["mallopt"]
    assert tuned["advice"][:2] == [False, True] and len(tuned["advice"]) % 2 == 0
    assert not tuned["numba"]
    assert tuned["theirs"] == 41


def test_each_numba_replacement_finds_the_names_it_relies_on():
    """A later numba that renames one of them fails here, instead of the replacement
    silently doing nothing."""
    from vrender.renderer.runtime import patches

    assert patches.missing() == {}
    assert len(patches.PATCHES) == 4


def test_the_render_command_applies_every_replacement(tmp_path):
    script = ("import sys\n"
              "from vrender.cli.main import main\n"
              "code = main(['house', '--size', '32x24', '-o', sys.argv[1]])\n"
              "from vrender.renderer.runtime import patches\n"
              "print(len(patches.APPLIED), code)\n")
    p = subprocess.run([sys.executable, "-c", script, str(tmp_path / "h.png")],
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    assert p.stdout.split() == ["4", "0"]
