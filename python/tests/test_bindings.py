"""lidarq's Python bindings against the CLI: the same records on the real frames, arrays read in
place, the conversion rule, errors with the CLI's messages, the GIL released while scoring."""

import math
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import lidarq
from conftest import (OUSTER_META, OUSTER_PCAP, calibration_config, cli_records, kitti_bag,
                      run_cli)

# Frames of every reader with the sensor they were recorded with.
REAL = [
    ("kitti_hdl64/000000.bin", "hdl64"),
    ("nuscenes_hdl32/n015-2018-07-24-11-22-45+0800__LIDAR_TOP__1532402927647951.pcd.bin", "hdl32"),
    ("wads_snow_sample/sample.bin", "wads"),
    ("radiate_fog_hdl32/velo_lidar/000018.csv", "hdl32"),
]


def as_json(value):
    """A Python record as json.loads gives the CLI's: arrays as lists, NaN as None."""
    if isinstance(value, dict):
        return {k: as_json(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return [as_json(v) for v in value.reshape(-1).tolist()]
    if isinstance(value, list):
        return [as_json(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


@pytest.mark.parametrize("frame,sensor", REAL)
def test_records_equal_the_cli_on_real_frames(cli, data, frame, sensor):
    path = str(data / frame)
    want = cli_records(cli, "score", "--sensor", sensor, "--cells", path)[0]
    scorer = lidarq.Scorer(sensor=sensor)
    got = scorer.score(path, cells=True)
    assert list(got) == list(want)  # the same keys in the same order
    assert as_json(got) == want
    cells = got["cells"]
    assert cells["moran"].shape == (want["grid"]["rows"], want["grid"]["cols"])
    assert cells["n"].dtype == np.int32 and cells["moran"].dtype == np.float64


def test_points_array_gives_the_files_record(cli, data):
    path = data / "kitti_hdl64/000000.bin"
    want = cli_records(cli, "score", path)[0]
    points = np.fromfile(path, dtype=np.float32).reshape(-1, 4)
    got = lidarq.score(points, source=str(path))
    assert as_json(got) == want
    # (N, 5) with a ring, as nuScenes stores it, with rows from rings too.
    nus = data / REAL[1][0]
    for extra in ([], ["--rows-from", "ring"]):
        want = cli_records(cli, "score", "--sensor", "hdl32", *extra, nus)[0]
        rows = np.fromfile(nus, dtype=np.float32).reshape(-1, 5)
        kw = {"rows_from": "ring"} if extra else {}
        assert as_json(lidarq.score(rows, "hdl32", source=str(nus), **kw)) == want


def test_score_image_equals_a_npy_frame(cli, tmp_path):
    rng = np.random.default_rng(7)
    rng_img = (5 + rng.random((64, 2048)) * 20).astype(np.float32)
    rng_img[rng.random((64, 2048)) < 0.1] = 0  # no returns
    intensity = rng.random((64, 2048)).astype(np.float32)
    path = tmp_path / "frame.npy"
    np.save(path, np.stack([rng_img, intensity], axis=-1))
    want = cli_records(cli, "score", "--gamma-ref", "0.4", path)[0]
    got = lidarq.score_image(rng_img, intensity, gamma_ref=0.4, source=str(path))
    assert as_json(got) == want


def test_float32_points_are_not_copied(data):
    # In a fresh interpreter, so that only this test's arrays are traced: NumPy reports every
    # array it allocates to tracemalloc, so scoring 2 M float32 points (32 MB) in place must add
    # none of that size; the float64 array of the same points must (the documented float32
    # copy), which shows the measurement would see one. (The scorer's own buffers are C++'s,
    # not traced: the input checks' per-point scratch does not blur the measurement.)
    script = """
import tracemalloc, numpy as np, lidarq
rng = np.random.default_rng(1)
p = rng.standard_normal((2_000_000, 4), dtype=np.float32); p *= 20   # in place: no temporary
s = lidarq.Scorer(backend="cpu")
s.score(p[:1000])
def peak_mb(points):
    tracemalloc.start(); tracemalloc.reset_peak()
    base = tracemalloc.get_traced_memory()[0]
    record = s.score(points)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert record["status"] == "ok"
    return (peak - base) / 2**20
in_place = peak_mb(p)
converted = peak_mb(p.astype(np.float64))
print(in_place, converted)
"""
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         timeout=120, check=True).stdout.split()
    in_place, converted = float(out[0]), float(out[1])
    assert in_place < 1, f"scoring float32 points allocated {in_place:.0f} MB of arrays"
    assert converted > 24, f"the float64 points' float32 copy took only {converted:.0f} MB"


def test_points_scored_in_place_get_the_input_checks(cli, data, tmp_path):
    # The checks run on the borrowed array, so its record is the file's: intensities all
    # zero (constant_intensity), and a grid finer than the sensor (grid_finer_than_sensor).
    points = np.fromfile(data / "kitti_hdl64/000000.bin", dtype=np.float32).reshape(-1, 4).copy()
    points[:, 3] = 0
    path = tmp_path / "dark.bin"
    points.tofile(path)
    for args, kw, kinds in [((), {}, {"constant_intensity"}),
                            (("--cols", "4096"), {"cols": 4096},
                             {"constant_intensity", "grid_finer_than_sensor"})]:
        want = cli_records(cli, "score", *args, path)[0]
        got = lidarq.Scorer(**kw).score(points, source=str(path))
        assert {w["kind"] for w in got["warnings"]} == kinds
        assert as_json(got) == want and list(got) == list(want)
    # A ring column that is not a ring is refused, as a .bin reader refuses it.
    rows = np.zeros((10, 5), dtype=np.float32)
    rows[3, 4] = 1.5
    with pytest.raises(lidarq.Error, match="point 3"):
        lidarq.score(rows)


def test_capture_and_bag_options_reach_frames_and_score_file(cli, data, tmp_path):
    pcap, meta = data / OUSTER_PCAP, data / OUSTER_META
    want = cli_records(cli, "score", "--meta", meta, pcap)
    assert len(want) == 3
    frames = list(lidarq.frames(pcap, meta=meta))
    assert [f.frame_index for f in frames] == [0, 1, 2] and all(f.is_image for f in frames)
    s = lidarq.Scorer(meta=meta)
    got = s.score_file(pcap)
    assert [as_json(r) for r in got] == want and list(got[0]) == list(want[0])
    assert [as_json(s.score(f)) for f in frames] == want
    missing = tmp_path / "missing.json"
    want = cli_records(cli, "score", "--meta", missing, pcap, check=False)
    with pytest.raises(lidarq.FileError) as e:
        list(lidarq.frames(pcap, meta=missing))
    assert str(e.value) == want[0]["error"] and "--meta" in str(e.value)
    assert [as_json(r) for r in lidarq.Scorer(meta=missing).score_file(pcap)] == want
    with pytest.raises(ValueError, match="--return: 'first' is not strongest, last or nearest"):
        lidarq.Scorer(return_="first")
    with pytest.raises(ValueError, match="--port"):
        list(lidarq.frames(pcap, meta=meta, port=70000))
    # A bag of two topics: --topic picks one.
    bag = kitti_bag(data, tmp_path / "drive.bag")
    want = cli_records(cli, "score", "--topic", "/points", bag)
    assert [r["topic"] for r in want] == ["/points"] * 3
    assert [as_json(r) for r in lidarq.Scorer(topic="/points").score_file(bag)] == want
    assert [f.fields["topic"] for f in lidarq.frames(bag, topic="/other")] == ["/other"]
    with pytest.raises(lidarq.Error, match="/other"):
        list(lidarq.frames(bag))  # two topics: the error lists them


def test_verdicts_equal_the_cli(cli, data, tmp_path):
    config = calibration_config(cli, data, tmp_path / "calibrated.toml")
    paths = sorted((data / "kitti_hdl64").glob("*.bin"))
    want = cli_records(cli, "score", "--config", config, *paths)
    s = lidarq.Scorer(config=config)
    got = [s.score(p) for p in paths]
    assert [as_json(r) for r in got] == want and list(got[0]) == list(want[0])
    assert {r["level"] for r in got} >= {0, 2} and "percentile" in got[0] and "z_score" in got[0]
    # --threshold overrides the calibration's thresholds, in a Scorer as in the CLI.
    want = cli_records(cli, "score", "--config", config, "--threshold", "0.6", *paths)
    got = [lidarq.score(np.fromfile(p, dtype=np.float32).reshape(-1, 4), config=config,
                        threshold=0.6, source=str(p)) for p in paths]
    assert [as_json(r) for r in got] == want
    assert [r["anomalous"] for r in got] == [r["score"] < 0.6 for r in got]


def test_conversion_rule(data):
    points = np.fromfile(data / "kitti_hdl64/000001.bin", dtype=np.float32).reshape(-1, 4)
    s = lidarq.Scorer()
    want = s.score(points)
    # Converted (a copy), the same values: other layouts and dtypes holding them.
    assert s.score(np.asfortranarray(points)) == want
    assert s.score(points.astype(np.float64)) == want
    wide = np.zeros((len(points), 8), dtype=np.float32)
    wide[:, :4] = points
    assert s.score(wide[:, :4]) == want  # strided rows
    assert s.score(points.astype(">f4")) == want  # big-endian
    ints = np.round(points * 10).astype(np.int32)
    assert s.score(ints) == s.score(ints.astype(np.float32))
    # Refused.
    for bad, words in [(points[:, :3], "shape"), (points.reshape(-1), "dimensions"),
                       (points > 0, "dtype bool"), (points.astype(np.complex64), "dtype complex"),
                       (np.array([["a"] * 4]), "dtype <U1")]:
        with pytest.raises(ValueError, match=words):
            s.score(bad)


def test_errors_carry_the_cli_message(cli, tmp_path):
    bad = tmp_path / "short.bin"
    bad.write_bytes(b"\0" * 10)
    record = cli_records(cli, "score", bad, check=False)[0]
    with pytest.raises(lidarq.Error) as e:
        lidarq.Scorer().score(str(bad))
    assert str(e.value) == record["error"]
    assert e.value.code == record["error_code"]
    missing = tmp_path / "missing.bin"
    record = cli_records(cli, "score", missing, check=False)[0]
    with pytest.raises(lidarq.FileError) as e:
        lidarq.Scorer().score(missing)
    assert isinstance(e.value, OSError) and str(e.value) == record["error"]
    with pytest.raises(lidarq.InvalidArgumentError, match="cell"):
        lidarq.Scorer(cell="8x")
    with pytest.raises(ValueError, match="sensor"):
        lidarq.Scorer(sensor="nope")
    with pytest.raises(TypeError, match="colour"):
        lidarq.Scorer(colour="red")


def test_scoring_releases_the_gil():
    # While one thread is inside a long score (2 M points), the main thread keeps running
    # Python: some of its iterations fall in the middle third of the call, which cannot happen
    # if the call held the GIL.
    rng = np.random.default_rng(3)
    points = rng.standard_normal((2_000_000, 4), dtype=np.float32) * 20
    scorer = lidarq.Scorer(backend="cpu", threads=1)
    span = {}

    def work():
        span["t0"] = time.monotonic()
        scorer.score(points)
        span["t1"] = time.monotonic()

    t = threading.Thread(target=work)
    ticks = []
    t.start()
    while t.is_alive():
        ticks.append(time.monotonic())
    t.join()
    third = (span["t1"] - span["t0"]) / 3
    middle = [x for x in ticks if span["t0"] + third < x < span["t1"] - third]
    assert middle, "no Python ran while the score was computed"


def test_scorer_is_reusable_and_batches(data):
    paths = sorted((data / "kitti_hdl64").glob("*.bin"))[:3]
    arrays = [np.fromfile(p, dtype=np.float32).reshape(-1, 4) for p in paths]
    s = lidarq.Scorer(sensor="hdl64")
    one_by_one = [s.score(a) for a in arrays]
    batch = s.score_batch(arrays)
    # The backend's batch sums in another order: the same record, the score to rounding.
    for b, o in zip(batch, one_by_one):
        assert b["score"] == pytest.approx(o["score"], abs=1e-9)
        assert {**b, "score": None} == {**o, "score": None}
    frames = [next(lidarq.frames(p)) for p in paths]
    by_frame = s.score_batch(frames)
    assert [r["source"] for r in by_frame] == [str(p) for p in paths]
    assert [r["score"] for r in by_frame] == [r["score"] for r in batch]
    assert s.backend == "cpu" and s.choice["requested"] == "auto"
    assert s.setup["sensor"] == "hdl64"


def test_frames_reads_files_and_directories(cli, data, tmp_path):
    # A directory as lidarq scan takes it (the data folder's licence .txt would be a frame).
    for p in (data / "kitti_hdl64").glob("*.bin"):
        (tmp_path / p.name).symlink_to(p)
    frames = list(lidarq.frames(tmp_path))
    files = sorted(str(p) for p in tmp_path.glob("*.bin"))
    assert [f.source for f in frames] == files
    f = frames[0]
    assert f.kind == "frame-file" and f.frame_index == 0 and f.timestamp is None
    assert not f.is_image and f.image is None and f.fields == {} and f.warnings == []
    raw = np.fromfile(files[0], dtype=np.float32).reshape(-1, 4)
    assert f.points.dtype == np.float32 and np.array_equal(f.points, raw)
    want = cli_records(cli, "score", files[0])[0]
    assert as_json(lidarq.Scorer().score(f)) == want
    with pytest.raises(lidarq.Error, match="no frame files"):
        list(lidarq.frames(data))
    with pytest.raises(lidarq.ParseError, match="REPO_LICENSE_BSD2.txt:3"):
        list(lidarq.frames(data / "kitti_hdl64"))


def test_vulkan_backend_agrees_and_validates(data):
    points = np.fromfile(data / "kitti_hdl64/000002.bin", dtype=np.float32).reshape(-1, 4)
    cpu = lidarq.score(points, backend="cpu")
    with lidarq.Scorer(backend="vulkan") as s:
        got = s.score_batch([points, points])
        assert s.backend == "vulkan" and s.device != "cpu"
    assert s.validation_messages() == []
    for r in got:
        assert r["backend"] == "vulkan"
        assert abs(r["score"] - cpu["score"]) < 1e-4
    with pytest.raises(ValueError, match="closed"):
        s.score(points)
