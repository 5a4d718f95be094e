"""The run cache: keys follow every parameter, writes are atomic, a corrupt entry is a miss."""
import json
import os

from activerod.comparisons.cache import RunCache, code_version, run_key, versions


def test_key_changes_with_any_parameter():
    spec = {"case": "spiral-passive", "links": 16, "params": {"EJ": 1e-3}, "dt": None}
    k = run_key(spec)
    assert k == run_key(json.loads(json.dumps(spec)))
    assert k != run_key({**spec, "links": 32})
    assert k != run_key({**spec, "params": {"EJ": 1.0001e-3}})
    assert k != run_key({**spec, "dt": 1e-4})


def test_versions_name_the_engines_and_the_code():
    v = versions()
    for name in ("numpy", "scipy", "pymunk", "mujoco", "activerod_code"):
        assert v[name], name
    assert len(code_version()) == 16


def test_put_get_roundtrip_and_atomic_files(tmp_path):
    c = RunCache(tmp_path)
    key = run_key({"a": 1})
    assert c.get(key) is None
    c.put(key, {"status": "completed", "x": [1, 2]})
    assert c.get(key) == {"status": "completed", "x": [1, 2]}
    leftovers = [p for p in tmp_path.rglob("*") if p.name.startswith(".tmp-")]
    assert leftovers == []


def test_corrupt_entry_is_a_miss(tmp_path):
    c = RunCache(tmp_path)
    key = run_key({"a": 2})
    c.put(key, {"ok": True})
    p = next(tmp_path.rglob(f"{key}.json"))
    p.write_text('{"truncated": ')
    assert c.get(key) is None


def test_disabled_cache_stores_nothing(tmp_path):
    c = RunCache(tmp_path, disabled=True)
    c.put("k" * 64, {"x": 1})
    assert c.get("k" * 64) is None
    assert not any(tmp_path.iterdir())


def test_environment_variable_sets_the_directory(tmp_path, monkeypatch):
    monkeypatch.setenv("ACTIVEROD_CACHE", str(tmp_path / "cachedir"))
    c = RunCache()
    c.put(run_key({"b": 1}), {"y": 2})
    assert (tmp_path / "cachedir").is_dir()
    assert os.listdir(tmp_path / "cachedir")
