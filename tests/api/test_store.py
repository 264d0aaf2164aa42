"""The terrain store (hexcot.api.store.TerrainStore) on its own: who uploaded a terrain (``owner``), deleting one
(both files gone, the bytes free at once, the loaded terrain dropped; bundled and unknown ids refused; safe
against a concurrent delete and uploads), the storage cap across worker processes (each its own store on one
data dir, uploading at once behind a barrier), and a stored .npz that fails its checksum: TerrainCorrupt naming
the id, both files quarantined, and over HTTP a 410 ``terrain_corrupt`` without path or traceback.
"""

from __future__ import annotations

import contextlib
import io
import json
import logging
import multiprocessing
import threading
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

with warnings.catch_warnings():  # starlette's TestClient warns about its httpx dependency, not about our code
    warnings.simplefilter("ignore")
    from fastapi.testclient import TestClient

from hexcot.api.app import create_app
from hexcot.api.errors import StoreError, TerrainCorrupt, TerrainNotFound, TerrainProtected, UploadError
from hexcot.api.settings import Settings
from hexcot.api.store import BUNDLED, BUNDLED_DIR, COMMIT_LOCK, QUARANTINE_DIR, LruCache, TerrainStore, keys_of

MAX_CELLS = 1_000_000


def npy_bytes(heights) -> bytes:
    buf = io.BytesIO()
    np.save(buf, np.asarray(heights, dtype=float))
    return buf.getvalue()


def make_store(data_dir: Path, **kw) -> TerrainStore:
    return TerrainStore(data_dir, max_cells=MAX_CELLS, **kw)


def put(store: TerrainStore, heights=None, *, filename: str = "t.npy", **kw):
    heights = np.zeros((4, 4)) if heights is None else heights
    return store.add(
        io.BytesIO(npy_bytes(heights)), filename=filename, options={"cell_size": 1.0}, max_bytes=10**7, **kw
    )


def files(data_dir: Path, folder: str = "terrains") -> set[str]:
    d = data_dir / folder
    return {p.name for p in d.iterdir()} if d.is_dir() else set()


def own_files(data_dir: Path, tid: str) -> list[Path]:
    return [data_dir / "terrains" / f"{tid}.{ext}" for ext in ("npz", "json")]


def sidecar(data_dir: Path, tid: str) -> dict:
    return json.loads((data_dir / "terrains" / f"{tid}.json").read_text())


def flip_bytes(path: Path) -> None:
    """Damage a file in place (same size): invert a few bytes in its middle."""
    data = bytearray(path.read_bytes())
    mid = len(data) // 2
    for i in range(mid, min(mid + 8, len(data))):
        data[i] ^= 0xFF
    path.write_bytes(bytes(data))


def _client(app) -> TestClient:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return TestClient(app, raise_server_exceptions=False)


# --------------------------------------------------------------------------------------------------------------
# Owner


def test_an_upload_records_its_owner_and_reads_it_back(tmp_path):
    store = make_store(tmp_path)
    rec = put(store, owner="tok-1a2b3c4d")
    assert rec.owner == "tok-1a2b3c4d" and rec.to_dict()["owner"] == "tok-1a2b3c4d"
    assert sidecar(tmp_path, rec.id)["owner"] == "tok-1a2b3c4d"
    again = make_store(tmp_path)  # another worker, or after a restart: read from the sidecar
    assert again.record(rec.id).owner == "tok-1a2b3c4d"
    assert again.terrain(rec.id)[1].owner == "tok-1a2b3c4d"
    assert [r.owner for r in again.records() if r.id == rec.id] == ["tok-1a2b3c4d"]


def test_the_owner_is_none_for_anonymous_uploads_bundled_terrains_and_old_sidecars(tmp_path):
    store = make_store(tmp_path)
    rec = put(store)
    assert rec.owner is None and rec.to_dict()["owner"] is None
    assert sidecar(tmp_path, rec.id)["owner"] is None
    for tid in BUNDLED:
        assert store.record(tid).owner is None and store.record(tid).to_dict()["owner"] is None
    old = put(store, owner="someone")
    path = tmp_path / "terrains" / f"{old.id}.json"
    data = json.loads(path.read_text())
    del data["owner"]  # a sidecar written before owners were recorded
    path.write_text(json.dumps(data))
    fresh = make_store(tmp_path)
    assert fresh.record(old.id).owner is None
    terrain, record = fresh.terrain(old.id)  # still loads: the checksum covers the .npz, not the sidecar
    assert record.owner is None and terrain.shape == (4, 4)


@pytest.mark.parametrize("owner", ["", "x" * 129, "a\nb", 42])
def test_a_malformed_owner_is_refused_before_anything_is_stored(tmp_path, owner):
    store = make_store(tmp_path)
    with pytest.raises(StoreError, match="'owner'"):
        put(store, owner=owner)
    assert files(tmp_path) == set()


# --------------------------------------------------------------------------------------------------------------
# Delete


def test_delete_removes_both_files_frees_their_bytes_and_drops_the_loaded_terrain(tmp_path):
    store = make_store(tmp_path)
    a = put(store, np.ones((4, 4)), filename="a.npy", owner="alice")
    b = put(store, np.zeros((4, 4)), filename="b.npy")
    store.terrain(a.id)
    store.terrain(b.id)
    assert len(store._uploaded) == 2  # both loaded
    before = store.usage_bytes()
    a_bytes = sum(p.stat().st_size for p in own_files(tmp_path, a.id))

    deleted = store.delete(a.id)

    assert deleted == a and deleted.owner == "alice"  # the record, for the caller to drop its graphs
    assert not any(p.exists() for p in own_files(tmp_path, a.id))
    assert files(tmp_path) == {f"{b.id}.npz", f"{b.id}.json"}  # nothing else left, nothing else touched
    assert store.usage_bytes() == before - a_bytes  # exactly the two files' sizes
    assert len(store._uploaded) == 1  # a dropped from the loaded terrains, b kept
    for lookup in (store.terrain, store.record):
        with pytest.raises(TerrainNotFound):
            lookup(a.id)
    assert a.id not in {r.id for r in store.records()}
    assert store.counts()["uploaded"] == 1
    assert store.terrain(b.id)[1] == b
    with pytest.raises(TerrainNotFound):  # a second delete of the same id
        store.delete(a.id)


def test_freed_bytes_count_for_the_storage_cap_at_once(tmp_path):
    probe = make_store(tmp_path / "probe")
    put(probe)
    one = probe.usage_bytes()  # what one such terrain takes (its .npz and sidecar)
    store = make_store(tmp_path / "data", max_storage_bytes=2 * one + one // 2)  # room for two, not three
    first, _ = put(store), put(store)
    with pytest.raises(UploadError) as full:
        put(store)
    assert full.value.code == "storage_full"
    store.delete(first.id)
    assert put(store).kind == "uploaded"  # the freed bytes are free at once
    assert store.usage_bytes() <= store.max_storage_bytes


def test_bundled_and_unknown_ids_cannot_be_deleted(tmp_path):
    store = make_store(tmp_path)
    kept = put(store)
    for tid in BUNDLED:
        with pytest.raises(TerrainProtected, match="bundled terrains cannot be deleted") as exc:
            store.delete(tid)
        assert tid in str(exc.value) and isinstance(exc.value, StoreError)
        assert (BUNDLED_DIR / BUNDLED[tid]).is_file()
        assert store.record(tid).kind == "bundled"
    for tid in ("no-such-terrain", "../terrains/" + kept.id, kept.id.upper(), "", "x" * 65, None, 3):
        with pytest.raises(TerrainNotFound):
            store.delete(tid)  # type: ignore[arg-type]
    assert files(tmp_path) == {f"{kept.id}.npz", f"{kept.id}.json"}


def test_a_delete_in_another_worker_is_seen_at_once(tmp_path):
    mine, theirs = make_store(tmp_path), make_store(tmp_path)  # two workers of one data dir
    rec = put(mine)
    mine.terrain(rec.id)  # loaded here
    theirs.delete(rec.id)
    with pytest.raises(TerrainNotFound):
        mine.terrain(rec.id)  # the sidecar is read from disk: gone for every worker
    assert len(mine._uploaded) == 0  # and this worker drops its loaded copy when it finds it gone
    with pytest.raises(TerrainNotFound):
        mine.delete(rec.id)


def test_concurrent_deletes_of_one_id_and_concurrent_uploads_are_safe(tmp_path):
    store = make_store(tmp_path)
    victims = [put(store, np.full((4, 4), float(i))) for i in range(4)]
    other = make_store(tmp_path)  # a second worker deleting the same ids
    outcomes: list[str] = []
    uploaded: list[str] = []
    lock = threading.Lock()
    start = threading.Barrier(9)

    def deleter(s: TerrainStore) -> None:
        start.wait(timeout=10)
        for v in victims:
            try:
                s.delete(v.id)
                result = "deleted"
            except TerrainNotFound:
                result = "not_found"
            with lock:
                outcomes.append(f"{v.id}:{result}")

    def uploader(seed: int) -> None:
        start.wait(timeout=10)
        for _ in range(3):
            rec = put(store, np.random.default_rng(seed).random((4, 4)))
            with lock:
                uploaded.append(rec.id)

    threads = [threading.Thread(target=deleter, args=(s,)) for s in (store, other, store, other, store, other)]
    threads += [threading.Thread(target=uploader, args=(seed,)) for seed in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=30)
    assert not any(t.is_alive() for t in threads)
    for v in victims:  # each id deleted exactly once; every other attempt was "not found"
        assert outcomes.count(f"{v.id}:deleted") == 1, outcomes
        assert outcomes.count(f"{v.id}:not_found") == 5, outcomes
    assert len(uploaded) == 9
    assert files(tmp_path) == {f"{tid}.{ext}" for tid in uploaded for ext in ("npz", "json")}
    assert {r.id for r in store.records() if r.kind == "uploaded"} == set(uploaded)


# --------------------------------------------------------------------------------------------------------------
# The storage cap across worker processes


def _upload_in_a_worker(data_dir: str, cap: int, content: bytes, no_flock: bool, barrier, results) -> None:
    """One worker process: its own TerrainStore on the shared data dir, one upload once both are ready.

    The commit step is made slow (0.3 s before the sidecar is written) so that two uploads started together are
    both inside it at once; ``no_flock`` takes the cross-process lock away (the control run)."""
    from hexcot.api import store as sm

    if no_flock:
        sm.file_lock = lambda path: contextlib.nullcontext()  # the store then holds its thread lock only (per process)
    write = sm._write_json_atomic

    def slow_write(path, obj):
        time.sleep(0.3)
        write(path, obj)

    sm._write_json_atomic = slow_write
    store = sm.TerrainStore(data_dir, max_cells=MAX_CELLS, max_storage_bytes=cap)
    barrier.wait(timeout=60)
    try:
        rec = store.add(io.BytesIO(content), filename="race.npy", options={"cell_size": 1.0}, max_bytes=10**6)
        results.put(("201", rec.id))
    except UploadError as exc:
        results.put((exc.code, str(exc)))


def _race(data_dir: Path, cap: int, content: bytes, *, no_flock: bool) -> list[str]:
    ctx = multiprocessing.get_context("spawn")
    barrier, results = ctx.Barrier(2), ctx.Queue()
    procs = [
        ctx.Process(target=_upload_in_a_worker, args=(str(data_dir), cap, content, no_flock, barrier, results))
        for _ in range(2)
    ]
    for p in procs:
        p.start()
    outcomes = [results.get(timeout=90)[0] for _ in procs]
    for p in procs:
        p.join(timeout=30)
        assert p.exitcode == 0
    return sorted(outcomes)


def test_two_worker_processes_uploading_at_once_never_pass_the_storage_cap(tmp_path):
    content = npy_bytes(np.zeros((2, 2)))
    probe = make_store(tmp_path / "probe")
    put(probe, np.zeros((2, 2)), filename="race.npy")
    (npz,) = (tmp_path / "probe" / "terrains").glob("*.npz")
    (js,) = (tmp_path / "probe" / "terrains").glob("*.json")
    n, s, u = npz.stat().st_size, js.stat().st_size, len(content)  # here about 600, 620 and 160 bytes
    # While an upload commits, usage counts its own .npz and whatever the other upload has on disk: at most the
    # other's staged file (u) and .npz (n), but never the other's sidecar, which is not written yet. So two
    # commits checked at the same time each see at most 2n + u + s <= cap and both pass, leaving 2n + 2s > cap
    # (as s > u). Checked one after the other (the flock), the second sees the first's .npz and sidecar and its
    # own .npz: 2n + s, plus its sidecar s, over the cap: refused.
    assert s > u, (n, s, u)
    cap = 2 * n + u + s + (s - u) // 2
    assert cap < 2 * n + 2 * s

    control = tmp_path / "control"  # without the flock: the race is real, the cap is passed
    assert _race(control, cap, content, no_flock=True) == ["201", "201"]
    assert make_store(control).usage_bytes() == 2 * n + 2 * s > cap

    data = tmp_path / "data"  # with it: one upload is stored, the other refused, the cap holds
    assert _race(data, cap, content, no_flock=False) == ["201", "storage_full"]
    assert make_store(data).usage_bytes() == n + s <= cap
    assert len([r for r in make_store(data).records() if r.kind == "uploaded"]) == 1
    assert (data / COMMIT_LOCK).is_file() and COMMIT_LOCK not in files(data)  # beside the folder, not in it


# --------------------------------------------------------------------------------------------------------------
# Checksum failures: quarantine


def test_a_corrupted_npz_raises_terrain_corrupt_naming_the_id_and_is_quarantined(tmp_path, caplog):
    store = make_store(tmp_path)
    rec = put(store)
    keep = put(store, np.ones((4, 4)))
    flip_bytes(tmp_path / "terrains" / f"{rec.id}.npz")
    with caplog.at_level(logging.ERROR, logger="hexcot.api"):
        with pytest.raises(TerrainCorrupt) as exc:
            store.terrain(rec.id)
    message = str(exc.value)
    assert rec.id in message and "quarantined" in message and "upload it again" in message
    assert str(tmp_path) not in message and "/" not in message  # the id, never a server path
    assert exc.value.terrain_id == rec.id and isinstance(exc.value, StoreError)
    assert files(tmp_path, QUARANTINE_DIR) == {f"{rec.id}.npz", f"{rec.id}.json"}  # both files, names kept
    assert files(tmp_path) == {f"{keep.id}.npz", f"{keep.id}.json"}
    assert rec.id not in {r.id for r in store.records()}
    for lookup in (store.terrain, store.record, store.delete):
        with pytest.raises(TerrainNotFound):
            lookup(rec.id)
    assert str(tmp_path / "terrains" / f"{rec.id}.npz") in caplog.text  # the log has the path
    assert "checksum" in caplog.text and "quarantine" in caplog.text
    assert store.terrain(keep.id)[1] == keep


def test_a_missing_npz_is_quarantined_too_and_a_second_quarantine_keeps_the_first(tmp_path):
    store = make_store(tmp_path)
    rec = put(store)
    sidecar_text = (tmp_path / "terrains" / f"{rec.id}.json").read_text()
    npz_bytes = (tmp_path / "terrains" / f"{rec.id}.npz").read_bytes()
    (tmp_path / "terrains" / f"{rec.id}.npz").unlink()
    with pytest.raises(TerrainCorrupt, match="is missing"):
        store.terrain(rec.id)
    assert files(tmp_path, QUARANTINE_DIR) == {f"{rec.id}.json"}
    # the same id damaged again (its files put back by hand, say): the quarantined ones are not overwritten
    (tmp_path / "terrains" / f"{rec.id}.json").write_text(sidecar_text)
    (tmp_path / "terrains" / f"{rec.id}.npz").write_bytes(npz_bytes[:-10])
    with pytest.raises(TerrainCorrupt, match="fails its checksum"):
        store.terrain(rec.id)
    quarantined = files(tmp_path, QUARANTINE_DIR)
    assert len(quarantined) == 3 and f"{rec.id}.json" in quarantined and f"{rec.id}.npz" in quarantined
    (suffixed,) = quarantined - {f"{rec.id}.json", f"{rec.id}.npz"}
    assert suffixed.startswith(f"{rec.id}.json.")  # the name kept, with a time stamp
    assert (tmp_path / QUARANTINE_DIR / f"{rec.id}.npz").read_bytes() == npz_bytes[:-10]
    assert files(tmp_path) == set()


def test_a_corrupt_uploaded_terrain_is_410_terrain_corrupt_over_http(tmp_path):
    client = _client(create_app(Settings(data_dir=tmp_path)))
    ids = []
    for _ in range(2):
        r = client.post("/terrains", files={"file": ("c.npy", npy_bytes(np.zeros((6, 6))))}, data={"cell_size": "1"})
        assert r.status_code == 201, r.text
        ids.append(r.json()["id"])
        flip_bytes(tmp_path / "terrains" / f"{ids[-1]}.npz")
    for tid, r in (
        (
            ids[0],
            client.post(
                "/route", json={"terrain": ids[0], "start": {"row": 0, "col": 0}, "goal": {"row": 2, "col": 2}}
            ),
        ),
        (ids[1], client.get(f"/terrains/{ids[1]}/hillshade.png")),
    ):
        assert r.status_code == 410, r.text
        assert set(r.json()) == {"error"}
        err = r.json()["error"]
        assert err["code"] == "terrain_corrupt" and err["field"] == "terrain", err
        assert tid in err["message"] and "quarantined" in err["message"]
        for leak in ("Traceback", str(tmp_path), "/tmp", "/work/", ".npz", 'File "'):
            assert leak not in r.text, (leak, r.text)
    for tid in ids:  # no longer listed or served
        assert client.get(f"/terrains/{tid}").status_code == 404
        assert (tmp_path / QUARANTINE_DIR / f"{tid}.npz").is_file()
    assert not {t["id"] for t in client.get("/terrains").json()["data"]} & set(ids)
    paths = client.get("/openapi.json").json()["paths"]
    assert "410" in paths["/terrains/{terrain_id}/hillshade.png"]["get"]["responses"]


def test_evicting_a_terrains_keys_from_a_cache_keeps_the_others():
    cache = LruCache(8)
    for key in (("a-1", "v1", "x"), ("a-1", "v2"), ("a-10", "v1"), ("b", "v1"), "a-1"):
        cache.get_or_build(key, lambda: object())
    assert cache.evict(keys_of("a-1")) == 2  # its graphs of every version; not "a-10", not a bare string key
    assert len(cache) == 3
    cache.get_or_build(("a-1", "v1", "x"), lambda: "rebuilt")
    assert cache.get_or_build(("a-1", "v1", "x"), lambda: "again") == ("rebuilt", True)
