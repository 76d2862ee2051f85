"""How the package gets to /usr/bin/python3 (docs/python.md): a .pth file naming the build's
package folder (what scripts/setup.sh writes into /usr/local/lib/python3.X/dist-packages), and
the CMake install component into a venv made from Debian's Python with its packages."""

import os
import subprocess
import sys

import numpy
import pytest

from conftest import SOURCE


def build_dir():
    b = os.environ.get("FMPC_BUILD_DIR")
    if not b:
        pytest.skip("FMPC_BUILD_DIR is not set: run through ctest")
    return b


def clean_env():
    e = dict(os.environ)
    e.pop("PYTHONPATH", None)
    return e


IMPORT = "import fmpc; sc = fmpc.load_scenario({!r}); print(fmpc.__file__, fmpc.run(sc, predicted=False).summary['success'])"


def test_pth_names_the_build(tmp_path):
    site = tmp_path / "site"
    site.mkdir()
    (site / "formation_mpc.pth").write_text(os.path.join(build_dir(), "python") + "\n")
    # -S: no site folders of this machine (one may hold such a .pth already); numpy's folder and ours only
    numpy_site = os.path.dirname(os.path.dirname(numpy.__file__))
    code = f"import site; site.addsitedir({str(site)!r}); site.addsitedir({numpy_site!r}); "
    code += IMPORT.format(str(SOURCE / "scenarios" / "swap2.yaml"))
    p = subprocess.run([sys.executable, "-S", "-c", code], capture_output=True, text=True, cwd=tmp_path, env=clean_env())
    assert p.returncode == 0, p.stderr
    assert p.stdout.split() == [os.path.join(build_dir(), "python", "fmpc", "__init__.py"), "True"]
    # setup.sh writes that line, for the release build, into the site folder of /usr/bin/python3
    setup = (SOURCE / "scripts" / "setup.sh").read_text()
    assert 'pth="$site_dir/formation_mpc.pth"' in setup and '"$repo/build/release/python"' in setup


def test_cmake_install_into_a_venv(tmp_path):
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", "--system-site-packages", str(venv)], check=True)
    p = subprocess.run(["cmake", "--install", build_dir(), "--component", "python", "--prefix", str(venv)],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    py = str(venv / "bin" / "python")
    p = subprocess.run([py, "-c", IMPORT.format(str(SOURCE / "scenarios" / "swap2.yaml"))], capture_output=True, text=True,
                       cwd=tmp_path, env=clean_env())
    assert p.returncode == 0, p.stderr
    where, ok = p.stdout.split()
    assert where.startswith(str(venv / "lib")) and where.endswith("site-packages/fmpc/__init__.py") and ok == "True"
    assert (venv / where).parent.joinpath("__init__.pyi").exists() and (venv / where).parent.joinpath("py.typed").exists()
