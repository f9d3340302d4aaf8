"""The generated-code cache (infra/gencache.py) imports only what this user wrote there.

Each case runs in a fresh interpreter (the cache keeps what a process has imported) with
the cache folders pointed into the test's temporary folder. A planted module writes a
marker file when it is imported: the marker must never appear.
"""

import os
import stat
import subprocess
import sys
import textwrap

import pytest

from eha_analysis.infra import gencache

BUILD = textwrap.dedent("""
    import sys
    from eha_analysis.infra import gencache
    mod = gencache.compile_module("probe", lambda: ["def answer():\\n    return 42\\n"],
                                  extra=("test",), header="\\n", jit=False)
    print(mod.answer(), mod.__file__)
""")
NAME = gencache.module_name("probe", extra=("test",), header="\n", jit=False)


def _run(tmp_path, **env):
    full = {**os.environ, "TMPDIR": str(tmp_path / "tmp"), **env}
    full.pop("EHA_CACHE_DIR", None) if "EHA_CACHE_DIR" not in env else None
    (tmp_path / "tmp").mkdir(exist_ok=True)
    proc = subprocess.run([sys.executable, "-c", BUILD], env=full, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    answer, path = proc.stdout.split()
    assert answer == "42"
    return proc, path


def _plant(folder, marker):
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"{NAME}.py").write_text(
        f"open({str(marker)!r}, 'w').write('ran')\ndef answer():\n    return 13\n")


def _unwritable_home(tmp_path):
    home = tmp_path / "home-is-a-file"
    home.write_text("")  # ~/.cache/... under a file: cannot be created
    return {"XDG_CACHE_HOME": str(home)}


def test_cache_folder_is_private(tmp_path):
    _, path = _run(tmp_path, EHA_CACHE_DIR=str(tmp_path / "c"))
    folder = tmp_path / "c" / "codegen"
    assert os.path.dirname(path) == str(folder)
    assert stat.S_IMODE(os.stat(folder).st_mode) == 0o700
    assert (folder / f"{NAME}.py.sha256").is_file()


def test_fallback_imports_a_module_another_user_planted_in_the_temporary_folder(tmp_path):
    # the home cache not writable: the fallback was a fixed folder in the temporary folder,
    # and whatever module sat there under the expected name was imported
    marker = tmp_path / "planted-code-ran"
    shared = tmp_path / "tmp" / f"eha_analysis-{os.getuid()}" / "codegen"
    _plant(shared, marker)
    os.chmod(shared, 0o777)  # a folder anybody could have written to
    proc, path = _run(tmp_path, **_unwritable_home(tmp_path))
    assert not marker.exists()
    assert stat.S_IMODE(os.stat(shared).st_mode) == 0o700  # emptied, then made private
    assert os.path.dirname(path) == str(shared)


@pytest.mark.skipif(os.getuid() != 0, reason="needs root to give a folder to another user")
def test_fallback_folder_of_another_user_is_not_used(tmp_path):
    marker = tmp_path / "planted-code-ran"
    theirs = tmp_path / "tmp" / f"eha_analysis-{os.getuid()}"
    _plant(theirs / "codegen", marker)
    for p in (theirs, theirs / "codegen", theirs / "codegen" / f"{NAME}.py"):
        os.chown(p, 65534, 65534)  # nobody
    proc, path = _run(tmp_path, **_unwritable_home(tmp_path))
    assert not marker.exists()
    assert not path.startswith(str(theirs))
    assert stat.S_IMODE(os.stat(os.path.dirname(path)).st_mode) == 0o700
    assert "no private cache folder" in proc.stderr


@pytest.mark.parametrize("damage", ["edited", "group-writable", "no-digest"])
def test_changed_or_exposed_module_is_regenerated(tmp_path, damage):
    env = {"EHA_CACHE_DIR": str(tmp_path / "c")}
    _, path = _run(tmp_path, **env)
    marker = tmp_path / "edited-code-ran"
    if damage == "edited":
        with open(path, "a") as fh:
            fh.write(f"\nopen({str(marker)!r}, 'w').write('ran')\n")
    elif damage == "group-writable":
        with open(path, "a") as fh:
            fh.write(f"\nopen({str(marker)!r}, 'w').write('ran')\n")
        os.unlink(path + ".sha256")  # and a digest to match the change, written by another
        gencache.write_atomic(path + ".sha256", gencache._digest(open(path, "rb").read()))
        os.chmod(path, 0o666)
    else:
        os.unlink(path + ".sha256")
    _run(tmp_path, **env)
    assert not marker.exists()
    assert gencache._trusted(gencache.Path(path))
