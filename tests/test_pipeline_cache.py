"""Stage cache: hits on equal inputs, misses on any change, partial or corrupted entries rejected;
entries appear whole, a lost race is a miss, and concurrent writers and readers of one key (real
processes) never see an error or a partial entry."""

import json
import multiprocessing
import os

from pipeline.cache import StageCache, code_version, input_key


def make_entry(cache, inputs, text="result"):
    scratch = cache.scratch("fe")
    (scratch.directory / "radial.csv").write_text(text)
    return cache.commit(scratch, "fe", inputs, {"wall_time_s": 1.0})


def test_hit_after_seal_and_miss_on_changed_input(tmp_path):
    cache = StageCache(tmp_path)
    make_entry(cache, {"bushing": "abc", "mesh": [6, 26, 9]})
    hit = cache.lookup("fe", {"mesh": [6, 26, 9], "bushing": "abc"})  # key order irrelevant
    assert hit is not None and hit.metadata() == {"wall_time_s": 1.0}
    assert cache.lookup("fe", {"bushing": "abc", "mesh": [6, 26, 10]}) is None


def test_a_result_being_written_is_not_visible(tmp_path):
    cache = StageCache(tmp_path)
    scratch = cache.scratch("fe")
    (scratch.directory / "radial.csv").write_text("half")
    assert cache.lookup("fe", {"x": 1}) is None
    assert cache.entry("fe", {"x": 1}).directory != scratch.directory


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


def test_loser_of_a_race_discards_its_copy_and_gets_the_winner(tmp_path):
    cache = StageCache(tmp_path)
    first, second = cache.scratch("fe"), cache.scratch("fe")
    (first.directory / "radial.csv").write_text("first")
    (second.directory / "radial.csv").write_text("second")
    won = cache.commit(first, "fe", {"x": 5})
    lost = cache.commit(second, "fe", {"x": 5})
    assert won == lost and (won.directory / "radial.csv").read_text() == "first"
    assert not second.directory.exists()
    assert sorted(p.name for p in (tmp_path / "fe").iterdir()) == [won.directory.name]


def test_a_forced_result_replaces_the_entry_whole(tmp_path):
    cache = StageCache(tmp_path)
    make_entry(cache, {"x": 7}, "old")
    scratch = cache.scratch("fe")
    (scratch.directory / "radial.csv").write_text("new")
    entry = cache.commit(scratch, "fe", {"x": 7}, replace=True)
    assert cache.lookup("fe", {"x": 7}) == entry and (entry.directory / "radial.csv").read_text() == "new"
    assert sorted(p.name for p in (tmp_path / "fe").iterdir()) == [entry.directory.name]


def test_sweep_removes_only_what_a_killed_run_left(tmp_path):
    cache = StageCache(tmp_path)
    entry = make_entry(cache, {"x": 8})
    (cache.scratch("fe").directory / "radial.csv").write_text("half")
    cache.scratch("rides")
    assert cache.sweep() == 2
    assert [p.name for p in tmp_path.glob("*/*")] == [entry.directory.name]
    assert cache.lookup("fe", {"x": 8}) == entry


def test_an_incomplete_entry_in_place_is_replaced_whole(tmp_path):
    """What a crash of an older version, or a disk error, may leave: a folder without manifest."""
    cache = StageCache(tmp_path)
    stale = cache.entry("fe", {"x": 6}).directory
    stale.mkdir(parents=True)
    (stale / "radial.csv").write_text("half")
    entry = make_entry(cache, {"x": 6}, "whole")
    assert cache.lookup("fe", {"x": 6}) == entry
    assert (entry.directory / "radial.csv").read_text() == "whole"
    assert sorted(p.name for p in (tmp_path / "fe").iterdir()) == [entry.directory.name]


def _hammer(root, keys, rounds, barrier, queue):
    """Write-or-read every key, many times, all processes on the same key at once; report every
    entry that was not whole, and how many races this process lost."""
    cache, bad, lost = StageCache(root), [], 0
    try:
        for _ in range(rounds):
            for k in range(keys):
                barrier.wait(timeout=60)
                inputs = {"key": k}
                entry = cache.lookup("fe", inputs)
                if entry is None:
                    scratch = cache.scratch("fe")
                    payload = {"key": k, "writer": os.getpid(), "data": list(range(2000))}
                    (scratch.directory / "a.json").write_text(json.dumps(payload))
                    (scratch.directory / "b.json").write_text(json.dumps(payload))
                    entry = cache.commit(scratch, "fe", inputs, {"writer": os.getpid()})
                    lost += entry.metadata()["writer"] != os.getpid()
                a = json.loads((entry.directory / "a.json").read_text())
                b = json.loads((entry.directory / "b.json").read_text())
                if a != b or a["key"] != k or entry.metadata()["writer"] != a["writer"]:
                    bad.append(k)
        queue.put(("ok", bad, lost))
    except Exception as exc:        # any error at all is a failure of the cache
        queue.put(("error", repr(exc), lost))


def test_concurrent_writers_and_readers_of_the_same_keys(tmp_path):
    context = multiprocessing.get_context("spawn")
    queue, barrier = context.Queue(), context.Barrier(4)
    workers = [context.Process(target=_hammer, args=(tmp_path, 20, 3, barrier, queue))
               for _ in range(4)]
    for w in workers:
        w.start()
    results = [queue.get(timeout=120) for _ in workers]
    for w in workers:
        w.join(timeout=30)
    assert [r[:2] for r in results] == [("ok", [])] * len(workers)
    assert sum(r[2] for r in results) > 0          # writers did race (and lost) for some keys
    entries = [p for p in (tmp_path / "fe").iterdir()]
    assert len(entries) == 20 and not [p for p in entries if p.name.startswith(".")]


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
