"""The installed Python module (tests/install/check.sh runs this against an installed prefix:
PYTHONPATH names its site folder, POMONA_CLI its `pomona`). Fresh random clouds each run."""
import json
import os
import subprocess
import tempfile

import numpy as np
import pytest

import pomona

CLI = os.environ.get("POMONA_CLI", "pomona")


def cluster(rng, centres, shift=0.0):
    """Fruitlet clouds {mask id: N x 3}: sphere shells of 5-7 mm radius around the centres."""
    out = {}
    for k, c in enumerate(centres):
        d = rng.normal(size=(300, 3))
        d *= rng.uniform(0.005, 0.007) / np.linalg.norm(d, axis=1, keepdims=True)
        out[k + 1] = (c + d + np.array([shift, 0.0, 0.0])).astype(np.float32)
    return out


@pytest.fixture(scope="module")
def dataset():
    with tempfile.TemporaryDirectory() as d:
        subprocess.run([CLI, "synth", "--out", d, "--clusters", "2", "--seed", str(np.random.SeedSequence().entropy % 100000)],
                       check=True, capture_output=True)
        yield d


def same_scores(x, y):
    """Scores of one pair in two batches: equal up to the batch's summation order in fp32. With
    bf16 products (the native backend's default on AVX512-BF16 / AMX CPUs) a bf16 rounding that
    flips on a last-bit difference moves a score by up to a few 1e-3."""
    native = next(d for d in pomona.devices() if d["type"] == "cpu-native")
    tol = dict(rtol=0, atol=1e-2) if native["bf16"] else dict(rtol=1e-4, atol=1e-5)
    return np.allclose(x, y, **tol)


def test_devices_lists_the_native_backend():
    devs = pomona.devices()
    assert any(d["type"] == "cpu-native" for d in devs)
    assert sum(1 for d in devs if d.get("selected")) == 1


@pytest.mark.parametrize("method", ["transformer", "icp"])
def test_matcher_matches_a_cluster_with_itself_moved(method):
    rng = np.random.default_rng()
    centres = rng.uniform(-0.03, 0.03, size=(5, 3))
    a, b = cluster(rng, centres), cluster(rng, centres, shift=0.001)
    m = pomona.Matcher(method=method, device="cpu-native")
    r = m.match(a, b)
    assert set(r) >= {"matches", "unmatched_a", "unmatched_b"}
    right = sum(1 for x in r["matches"] if x["a_mask"] == x["b_mask"])
    assert right >= 4, r  # five fruitlets; one more or less
    many = m.match_many([(a, b), (b, a)])
    assert len(many) == 2
    # the same pair in a batch of two: the same matches, scores as same_scores says
    assert [(x["a_mask"], x["b_mask"]) for x in many[0]["matches"]] == [(x["a_mask"], x["b_mask"]) for x in r["matches"]]
    assert same_scores([x["score"] for x in many[0]["matches"]], [x["score"] for x in r["matches"]])


def test_vulkan_and_native_give_the_same_matches():
    rng = np.random.default_rng()
    centres = rng.uniform(-0.03, 0.03, size=(6, 3))
    a, b = cluster(rng, centres), cluster(rng, centres, shift=0.002)
    native = pomona.Matcher(device="cpu-native").match(a, b)
    vulkan = pomona.Matcher(device="llvmpipe").match(a, b)
    assert [(x["a_mask"], x["b_mask"]) for x in native["matches"]] == [(x["a_mask"], x["b_mask"]) for x in vulkan["matches"]]


def test_bad_input_raises_one_line_errors():
    m = pomona.Matcher(device="cpu-native")
    with pytest.raises(pomona.Error, match="fruitlet 3 is not an N x 3 array"):
        m.match({3: np.zeros((10, 2), np.float32)}, {1: np.zeros((10, 3), np.float32)})
    with pytest.raises(pomona.Error, match="/nonexistent/capture"):
        pomona.extract("/nonexistent/capture")
    with pytest.raises(pomona.Error):
        pomona.Matcher(model="/nonexistent/model.safetensors", device="cpu-native")
    # The typed code: a device that is not there is a NoDeviceError (still a pomona.Error).
    with pytest.raises(pomona.NoDeviceError, match="no-such-device-anywhere"):
        pomona.Matcher(device="no-such-device-anywhere")


def test_extract_track_and_evaluate_a_synthetic_orchard(dataset):
    pairs = json.load(open(os.path.join(dataset, "pairs.json")))
    first = pairs[0] if isinstance(pairs, list) else pairs["pairs"][0]
    a, b = os.path.join(dataset, first["a"]), os.path.join(dataset, first["b"])
    clouds = pomona.extract(a, device="cpu-native")
    assert clouds and all(v.ndim == 2 and v.shape[1] == 3 and v.dtype == np.float32 for v in clouds.values())
    m = pomona.Matcher(device="cpu-native")
    r = m.match(a, b)
    assert r["matches"]
    # folders repeated across pairs, and a folder beside a dict of clouds: each extracted once
    # (the same matches; scores as same_scores says)
    many = m.match_many([(a, b), (a, b), (clouds, b)])
    ids = lambda res: [(x["a_mask"], x["b_mask"]) for x in res["matches"]]
    for x in many:
        assert ids(x) == ids(r)
        assert same_scores([y["score"] for y in x["matches"]], [y["score"] for y in r["matches"]])
    with tempfile.TemporaryDirectory() as d:
        t = pomona.Tracker(os.path.join(d, "season.db"), device="cpu-native")
        first_line, second_line = t.add_capture(a), t.add_capture(b)
        assert first_line["capture"] == first["a"] and second_line["capture"] == first["b"]
        assert any(m.get("fruitlet") for m in second_line["masks"])
        assert t.observations(first["b"])
    # evaluate extracts the clouds it needs first (DATASET/clouds/), as `pomona eval` does
    assert not os.path.isdir(os.path.join(dataset, "clouds"))
    report = pomona.evaluate(dataset, method="icp", split="all", device="cpu-native")
    assert os.path.isdir(os.path.join(dataset, "clouds"))
    assert report["overall"]["pairs"] == len(pairs if isinstance(pairs, list) else pairs["pairs"])
    assert 0.0 <= report["overall"]["f1"] <= 1.0
