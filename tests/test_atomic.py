"""bushride.atomic: files and folders appear whole or not at all."""

import pytest

from bushride.atomic import atomic_folder, replace_folder, write_text_atomic


def names(folder):
    return sorted(p.name for p in folder.iterdir())


def test_atomic_folder_replaces_the_whole_folder(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "old.csv").write_text("old\n")
    with atomic_folder(out) as tmp:
        assert tmp.parent == tmp_path and tmp.name.startswith(".out.") and names(tmp) == []
        write_text_atomic(tmp / "new.csv", "new\n")
        assert names(out) == ["old.csv"]            # nothing visible before the end
    assert names(out) == ["new.csv"] and names(tmp_path) == ["out"]
    assert (out / "new.csv").read_text() == "new\n"
    assert oct(out.stat().st_mode & 0o777) == "0o755"


@pytest.mark.parametrize("error", [RuntimeError("failed"), KeyboardInterrupt()])
def test_atomic_folder_keeps_the_old_folder_on_any_exception(tmp_path, error):
    out = tmp_path / "out"
    out.mkdir()
    (out / "old.csv").write_text("old\n")
    with pytest.raises(type(error)):
        with atomic_folder(out) as tmp:
            (tmp / "half.csv").write_text("half\n")
            raise error
    assert names(out) == ["old.csv"] and names(tmp_path) == ["out"]


def test_atomic_folder_creates_a_new_folder_and_parents(tmp_path):
    out = tmp_path / "a" / "b"
    with atomic_folder(out) as tmp:
        (tmp / "x").write_text("x")
    assert names(out) == ["x"] and names(tmp_path / "a") == ["b"]


def test_replace_folder_over_an_existing_one(tmp_path):
    new, old = tmp_path / "new", tmp_path / "old"
    new.mkdir()
    old.mkdir()
    (new / "n").write_text("n")
    (old / "o").write_text("o")
    assert replace_folder(new, old) == old
    assert names(old) == ["n"] and names(tmp_path) == ["old"]
