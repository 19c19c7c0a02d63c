"""`lidarq scan --shard I/N` and `lidarq merge`: N parts merged are the unsharded scan."""

import json

import pytest

from conftest import read_jsonl, run_cli


@pytest.fixture(scope="module")
def fog(data):
    return data / "radiate_fog_hdl32" / "velo_lidar"


@pytest.fixture(scope="module")
def whole(cli, fog, tmp_path_factory):
    out = tmp_path_factory.mktemp("whole") / "all.jsonl"
    run_cli(cli, "scan", fog, "--sensor", "hdl32", "--every", "2", "--output", out)
    return out


@pytest.mark.parametrize("n", [1, 3])
def test_shards_merged_equal_the_whole_scan(cli, fog, whole, tmp_path, n):
    parts = []
    for i in range(n):
        part = tmp_path / f"part{i}.jsonl"
        run_cli(cli, "scan", fog, "--sensor", "hdl32", "--every", "2", "--shard", f"{i}/{n}",
                "--output", part)
        parts.append(part)
    sizes = [len(read_jsonl(p)) for p in parts]
    assert sum(sizes) == len(read_jsonl(whole)) and max(sizes) - min(sizes) <= 1
    merged = tmp_path / "merged.jsonl"
    # Out of order and with a part given twice: each frame once, in sequence order.
    run_cli(cli, "merge", merged, *reversed(parts), parts[0])
    assert merged.read_bytes() == whole.read_bytes()


def test_merge_refuses_other_settings_and_skips_a_partial_line(cli, fog, whole, tmp_path):
    other = tmp_path / "other.jsonl"
    run_cli(cli, "scan", fog, "--sensor", "hdl32", "--cell", "4x64", "--shard", "0/5",
            "--output", other)
    p = run_cli(cli, "merge", tmp_path / "m.jsonl", whole, other, check=False)
    assert p.returncode == 2
    assert "made with other settings" in p.stderr and "cell" in p.stderr
    assert not (tmp_path / "m.jsonl").exists()
    # A killed part: its partial last line is left out, with a warning.
    cut = tmp_path / "cut.jsonl"
    text = whole.read_text()
    cut.write_text(text[: len(text) - 20])
    p = run_cli(cli, "merge", tmp_path / "m.jsonl", cut)
    assert "partial last line" in p.stderr
    assert read_jsonl(tmp_path / "m.jsonl") == read_jsonl(whole)[:-1]
    # An existing output is kept unless --force.
    p = run_cli(cli, "merge", tmp_path / "m.jsonl", whole, check=False)
    assert p.returncode == 2 and "--force" in p.stderr


@pytest.mark.parametrize("bad", ["3/3", "1", "a/2", "-1/2", "0/0", "1/2/3"])
def test_bad_shard_is_a_usage_error(cli, fog, tmp_path, bad):
    p = run_cli(cli, "scan", fog, "--shard", bad, "--output", tmp_path / "x.jsonl", check=False)
    assert p.returncode == 2 and f"--shard '{bad}'" in p.stderr
    assert not (tmp_path / "x.jsonl").exists() or (tmp_path / "x.jsonl").stat().st_size == 0
