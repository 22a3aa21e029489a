"""The package build compiles the kernels into the wheel (pyproject.toml holds the rest).

``build_py`` lays the package out in the build folder; then every kernel is compiled (or,
when this checkout's ``renderer/compiled/`` holds them for the same sources, numba and
target, loaded) by ``render warmup`` run from that folder, into the package's own
``compiled/`` folder there, which the wheel carries. An installation of the wheel into any
folder of any machine of the same platform with the baseline CPU's features loads them at
its first command (renderer/runtime/cache.py). ``VRENDER_BUILD_KERNELS=0`` builds a wheel
without them; an editable installation has none (its kernels are the checkout's).
"""
import os
import shutil
import subprocess
import sys

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = os.path.dirname(os.path.abspath(__file__))

#: run from the build folder: the warm-up over the package as the wheel will hold it
WARMUP = """
import sys
sys.path.insert(0, sys.argv[1])
from vrender.cli.main import main
code = main(["warmup"])
from vrender.renderer.runtime import cache
print(cache.tag())
sys.exit(code)
"""


class build_py_with_kernels(build_py):
    """build_py, then the kernels compiled into the built package."""

    def run(self):
        # absolute: the warm-up runs from the build folder, where a relative path (as
        # build_lib is) would name another folder inside it
        build_lib = os.path.abspath(self.build_lib)
        if not self.editable_mode:
            # a build folder left by an earlier build would hand its files (a module since
            # removed, kernels of other sources) to this wheel
            shutil.rmtree(build_lib, ignore_errors=True)
        super().run()
        if self.editable_mode or os.environ.get("VRENDER_BUILD_KERNELS", "1") == "0":
            return
        compiled = os.path.join(build_lib, "vrender", "renderer", "compiled")
        shutil.rmtree(compiled, ignore_errors=True)
        checkout = os.path.join(HERE, "renderer", "compiled")
        if os.path.isdir(checkout):
            # the checkout's kernels, by content: the warm-up keeps those of these sources
            shutil.copytree(checkout, compiled, ignore=shutil.ignore_patterns("*.tmp"))
        env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_CACHE")}
        env["VRENDER_KERNEL_CACHE"] = compiled
        done = subprocess.run([sys.executable, "-c", WARMUP, build_lib], env=env,
                              cwd=build_lib, stdout=subprocess.PIPE, text=True, check=True)
        tag = done.stdout.strip().splitlines()[-1]
        for entry in os.listdir(compiled):      # other numbas', other targets' folders
            if entry != tag:
                shutil.rmtree(os.path.join(compiled, entry))
        for folder, dirs, _ in os.walk(build_lib):  # the warm-up's bytecode: pip's own
            if "__pycache__" in dirs:
                dirs.remove("__pycache__")
                shutil.rmtree(os.path.join(folder, "__pycache__"))


setup(cmdclass={"build_py": build_py_with_kernels})
