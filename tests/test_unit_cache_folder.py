"""The compile cache's folder (runtime/integrate/compiled.py, `private_cache`): 0700 whoever creates
it, when several processes create it at once, under any umask; one others may write is refused."""

from __future__ import annotations

import os
import stat
import threading

import pytest

from vehicle_eom.runtime.errors import CompileCacheError
from vehicle_eom.runtime.integrate import compiled


def mode(path) -> int:
    return stat.S_IMODE(os.stat(path).st_mode)


@pytest.fixture
def umask():
    saved = os.umask(0o022)
    yield os.umask
    os.umask(saved)


def test_the_loser_of_the_race_finds_it_made_with_the_umask_and_tightens_it(tmp_path, monkeypatch, umask):
    folder = tmp_path / "cache"
    real = os.mkdir

    def racer_first(path, mode=0o777, **kwargs):  # another process (an older version, mkdir -p) won
        if os.fspath(path) == os.fspath(folder):
            real(path)  # 0755 under the umask
            raise FileExistsError(path)
        return real(path, mode, **kwargs)

    monkeypatch.setattr(compiled.os, "mkdir", racer_first)
    assert compiled.private_cache(folder) == folder
    assert mode(folder) == 0o700


@pytest.mark.parametrize("mask, others", [(0o022, "private"), (0o002, "private"), (0o277, "private"),
                                          (0o000, "private"), (0o022, "makedirs"), (0o277, "makedirs")])  # fmt: skip
def test_creators_at_once_leave_it_0700_under_any_umask(tmp_path, umask, mask, others):
    """Five creators at once: vehicle-eom processes, or one that makes it with the umask's mode (a
    group-writable umask then makes a folder that is refused, the test above)."""
    umask(mask)
    for k in range(10):
        folder = tmp_path / f"cache{k}" / "vehicle-eom"  # its parent missing too
        start = threading.Barrier(5)
        errors = []

        def create(how, folder=folder, start=start, errors=errors):
            start.wait()
            try:
                if how == "makedirs":  # a process that creates it with the umask's mode
                    os.makedirs(folder, exist_ok=True)
                else:
                    compiled.private_cache(folder)
            except Exception as err:  # collected and shown below
                errors.append(err)

        threads = [threading.Thread(target=create, args=(h,)) for h in [others] + ["private"] * 4]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        assert errors == [] and mode(folder) == 0o700, (errors, oct(mode(folder)))


def test_a_folder_others_may_write_is_refused_not_tightened(tmp_path, umask):
    folder = tmp_path / "cache"
    folder.mkdir()
    os.chmod(folder, 0o775)
    with pytest.raises(CompileCacheError, match=rf"folder {folder} is writable by group .* chmod 700 {folder}"):
        compiled.private_cache(folder)
    assert mode(folder) == 0o775


def test_a_folder_that_cannot_be_made_private_is_named(tmp_path, monkeypatch, umask):
    folder = tmp_path / "cache"
    folder.mkdir(mode=0o755)

    def refuse(path, mode, **kwargs):
        raise PermissionError(1, "Operation not permitted", str(path))

    monkeypatch.setattr(compiled.os, "chmod", refuse)
    with pytest.raises(CompileCacheError, match=rf"{folder} cannot be made private \(mode 0755, and chmod failed: "
                                                rf"Operation not permitted\); chmod 700 {folder}"):  # fmt: skip
        compiled.private_cache(folder)
