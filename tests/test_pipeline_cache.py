"""Stage cache: hits on equal inputs, misses on any change, partial or corrupted entries rejected."""

from pipeline.cache import StageCache, code_version, input_key


def make_entry(cache, inputs, text="result"):
    entry = cache.fresh("fe", inputs)
    (entry.directory / "radial.csv").write_text(text)
    entry.seal({"wall_time_s": 1.0})
    return entry


def test_hit_after_seal_and_miss_on_changed_input(tmp_path):
    cache = StageCache(tmp_path)
    make_entry(cache, {"bushing": "abc", "mesh": [6, 26, 9]})
    hit = cache.lookup("fe", {"mesh": [6, 26, 9], "bushing": "abc"})  # key order irrelevant
    assert hit is not None and hit.metadata() == {"wall_time_s": 1.0}
    assert cache.lookup("fe", {"bushing": "abc", "mesh": [6, 26, 10]}) is None


def test_unsealed_entry_is_partial(tmp_path):
    cache = StageCache(tmp_path)
    entry = cache.fresh("fe", {"x": 1})
    (entry.directory / "radial.csv").write_text("half")
    assert cache.lookup("fe", {"x": 1}) is None


def test_corrupted_file_or_manifest_is_detected(tmp_path):
    cache = StageCache(tmp_path)
    entry = make_entry(cache, {"x": 2})
    (entry.directory / "radial.csv").write_text("tampered")
    assert cache.lookup("fe", {"x": 2}) is None
    entry = make_entry(cache, {"x": 3})
    entry.manifest_path.write_text("{not json")
    assert cache.lookup("fe", {"x": 3}) is None
    entry = make_entry(cache, {"x": 4})
    (entry.directory / "radial.csv").unlink()
    assert cache.lookup("fe", {"x": 4}) is None


def test_fresh_clears_previous_content(tmp_path):
    cache = StageCache(tmp_path)
    make_entry(cache, {"x": 5})
    entry = cache.fresh("fe", {"x": 5})
    assert list(entry.directory.iterdir()) == []


def test_input_key_is_stable_and_sensitive():
    assert input_key({"a": 1, "b": [1.0, 2.0]}) == input_key({"b": [1.0, 2.0], "a": 1})
    assert input_key({"a": 1.0}) != input_key({"a": 1.01})


def test_code_version_covers_a_package_or_one_module(tmp_path, monkeypatch):
    pkg = tmp_path / "codever_pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "stage.py").write_text("X = 1\n")
    (pkg / "other.py").write_text("Y = 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    whole, module = code_version("codever_pkg"), code_version("codever_pkg.stage")
    (pkg / "other.py").write_text("Y = 2\n")
    assert code_version("codever_pkg") != whole and code_version("codever_pkg.stage") == module
    (pkg / "stage.py").write_text("X = 2\n")
    assert code_version("codever_pkg.stage") != module
