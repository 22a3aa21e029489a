"""The package's build backend: setuptools', with the runtime's dependencies in the
isolated environment of a wheel build, which compiles the kernels into the wheel
(setup.py). An editable build compiles nothing, so it needs nothing more than setuptools:
its kernels are the checkout's, which ``render warmup`` fills."""
import os
import tomllib

from setuptools import build_meta as _setuptools
from setuptools.build_meta import *  # noqa: F401,F403  (every hook not defined here)

_HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _runtime_dependencies() -> list:
    with open(os.path.join(_HERE, "pyproject.toml"), "rb") as f:
        return list(tomllib.load(f)["project"]["dependencies"])


def get_requires_for_build_wheel(config_settings=None):
    extra = [] if os.environ.get("VRENDER_BUILD_KERNELS", "1") == "0" else \
        _runtime_dependencies()
    return _setuptools.get_requires_for_build_wheel(config_settings) + extra
