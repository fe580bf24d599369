"""The built wheel as a user installs it: not editable, into a fresh virtual environment.

``make dist`` builds the sdist and the wheel into ``dist/`` and runs this test with
``ANTISLIP_DIST=dist``; without that variable the test is skipped, since it takes minutes
(a virtual environment, the dependencies, numba compiling the learning kernels). It installs
the wheel into a new virtual environment, with its dependencies from the package index
(pip's cache), or, with ``ANTISLIP_DIST_DEPS=here``, from this environment (offline: its
site-packages are put on the new environment's path, the wheel's antislip first, and the
editable install of this checkout stays out). Then, from a folder outside the checkout:
``antislip --version``, and a short ``antislip learn`` twice.

The numba cache then lives beside an installed package that its user may not write to. The
installed package is made read-only (as root, which writes anywhere, the commands run as
the unprivileged user ``nobody`` instead), so numba must fall back to the user-wide cache
(``$XDG_CACHE_HOME/numba``): the first run writes it and works, the second loads it and
writes nothing (the cache files the same, by name and modification time), and gives the
same run.
"""

from __future__ import annotations

import os
import shutil
import stat
import subprocess
import sys
import tarfile
import tempfile
import zipfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from antislip._version import __version__
from guards import HANG_GUARD

pytestmark = pytest.mark.slow

DIST = os.environ.get("ANTISLIP_DIST")
NOBODY = 65534


def _wheel() -> Path:
    if not DIST:
        pytest.skip("ANTISLIP_DIST names no dist/ folder: run by 'make dist'")
    wheels = sorted(Path(DIST).glob("antislip-*.whl"))
    assert len(wheels) == 1, f"{DIST}: expected one antislip wheel, found {wheels}"
    return wheels[0].resolve()


@pytest.fixture
def world() -> Iterator[Path]:
    """A folder every user may enter (pytest's tmp_path is private to root when root)."""
    root = Path(tempfile.mkdtemp(prefix="antislip-dist-"))
    root.chmod(0o755)
    try:
        yield root
    finally:
        for dirpath, _, _ in os.walk(root):  # give writes back, so the folder can go
            os.chmod(dirpath, stat.S_IRWXU | stat.S_IRGRP | stat.S_IXGRP)
        shutil.rmtree(root)


def _run(argv: list[str], env: dict[str, str], cwd: Path, as_nobody: bool) -> str:
    if as_nobody:
        argv = ["setpriv", f"--reuid={NOBODY}", f"--regid={NOBODY}", "--clear-groups", *argv]
    proc = subprocess.run(
        argv, env=env, cwd=cwd, capture_output=True, text=True, timeout=HANG_GUARD
    )
    assert proc.returncode == 0, f"{argv}: exit {proc.returncode}\n{proc.stdout}\n{proc.stderr}"
    return proc.stdout


def _install(wheel: Path, venv: Path) -> Path:
    """A fresh venv at ``venv`` with ``wheel`` installed; its site-packages folder."""
    here = os.environ.get("ANTISLIP_DIST_DEPS", "index") == "here"
    subprocess.run(
        [sys.executable, "-m", "venv", *(["--without-pip"] if here else []), str(venv)],
        check=True, timeout=HANG_GUARD,
    )  # fmt: skip
    py = venv / "bin" / "python"
    site = Path(
        subprocess.run(
            [py, "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
            check=True, capture_output=True, text=True, timeout=HANG_GUARD,
        ).stdout.strip()
    )  # fmt: skip
    if here:  # the wheel alone, then this environment's packages after it on the path
        subprocess.run(
            [sys.executable, "-m", "pip", "--python", str(py), "install", "--quiet",
             "--no-deps", str(wheel)],
            check=True, timeout=HANG_GUARD,
        )  # fmt: skip
        ours = [p for p in sys.path if p.endswith("site-packages")]
        (site / "zz_antislip_test_deps.pth").write_text("\n".join(ours) + "\n")
    else:
        subprocess.run(
            [py, "-m", "pip", "install", "--quiet", "--disable-pip-version-check", str(wheel)],
            check=True, timeout=HANG_GUARD,
        )  # fmt: skip
    return site


def _cache_files(root: Path) -> dict[str, int]:
    """numba's cache files under ``root``: path -> modification time [ns]."""
    return {
        str(p.relative_to(root)): p.stat().st_mtime_ns
        for p in root.rglob("*")
        if p.suffix in (".nbi", ".nbc")
    }


def test_the_wheel_installs_and_runs_from_a_read_only_site_packages(world: Path) -> None:
    wheel = _wheel()
    with zipfile.ZipFile(wheel) as zf:
        names = zf.namelist()
    assert "antislip/py.typed" in names and "antislip/_version.py" in names
    assert not [n for n in names if n.endswith((".nbi", ".nbc", ".pyc"))]  # no stale caches
    sdists = list(wheel.parent.glob("antislip-*.tar.gz"))
    assert len(sdists) == 1, sdists
    with tarfile.open(sdists[0]) as tf:
        members = {m.name.split("/", 1)[-1] for m in tf.getmembers()}
    assert {"CHANGELOG.md", "LICENSE", "README.md", "src/antislip/_version.py"} <= members
    assert not [n for n in members if n.endswith((".nbi", ".nbc", ".pyc"))]
    site = _install(wheel, world / "venv")
    package = site / "antislip"
    as_nobody = os.geteuid() == 0
    if as_nobody and shutil.which("setpriv") is None:
        pytest.skip("root writes anywhere, and setpriv is missing to run as another user")
    for dirpath, _, filenames in os.walk(package):  # read-only, as a system install
        for name in filenames:
            os.chmod(os.path.join(dirpath, name), 0o444)
        os.chmod(dirpath, 0o555)
    work = world / "work"
    cache = world / "cache"
    for d in (work, cache, world / "home"):
        d.mkdir()
        d.chmod(0o777)  # the unprivileged user writes here
    env = {
        "PATH": f"{world / 'venv' / 'bin'}:/usr/bin:/bin",
        "HOME": str(world / "home"),
        "XDG_CACHE_HOME": str(cache),
        "MPLBACKEND": "Agg",
        "MPLCONFIGDIR": str(world / "home"),
        "NUMBA_NUM_THREADS": "1",
    }
    bin_ = world / "venv" / "bin"
    out = _run([str(bin_ / "antislip"), "--version"], env, work, as_nobody)
    assert out.strip() == f"antislip {__version__}"
    where = _run([str(bin_ / "python"), "-c", "import antislip; print(antislip.__file__)"],
                 env, work, as_nobody)  # fmt: skip
    assert Path(where.strip()).parent == package  # the wheel's, not this checkout's

    learn = [str(bin_ / "antislip"), "learn", "--steps", "300"]
    _run([*learn, "--out", str(work / "first")], env, work, as_nobody)
    first = _cache_files(cache)
    assert first, "numba wrote no cache beside a read-only site-packages"
    assert not _cache_files(package)  # nothing was written into the installed package
    _run([*learn, "--out", str(work / "second")], env, work, as_nobody)
    assert _cache_files(cache) == first  # warm: loaded, nothing compiled or written again
    for name in ("weights.npz", "run.npz", "metrics.json"):
        assert (work / "first" / name).is_file() and (work / "second" / name).is_file()
    with np.load(work / "first" / "run.npz") as a, np.load(work / "second" / "run.npz") as b:
        assert sorted(a.files) == sorted(b.files)
        for k in a.files:
            np.testing.assert_array_equal(a[k], b[k])
