"""Saved runs (NavResult.save, tn.load_result): every field back bit for bit, files that
load with allow_pickle=False, and damaged files or other format versions refused with a
trinav error naming the file and the problem."""

from __future__ import annotations

import dataclasses
import io
import json
import math
import zipfile

import numpy as np
import pytest

import trinav as tn
from trinav.sim import runfile


def same(a, b, where: str = "") -> None:
    """`a` and `b` equal all the way down: arrays by np.array_equal with their dtype and
    shape, floats bit for bit (NaN equal to NaN), containers element by element."""
    if isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray), where
        assert (a.dtype, a.shape) == (b.dtype, b.shape), where
        assert np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), where
        assert a.tobytes() == b.tobytes(), where  # bit for bit, the sign of zeros too
    elif isinstance(a, float):
        assert type(b) is float, (where, type(b))
        assert (math.isnan(a) and math.isnan(b)) or a.hex() == b.hex(), (where, a, b)
    elif isinstance(a, (list, tuple)):
        assert type(a) is type(b) and len(a) == len(b), (where, type(a), type(b))
        for i, (x, y) in enumerate(zip(a, b)):
            same(x, y, f"{where}[{i}]")
    elif isinstance(a, dict):
        assert isinstance(b, dict) and list(a) == list(b), (where, list(a), list(b))
        for k in a:
            same(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, tn.Track):
        assert isinstance(b, tn.Track), where
        for f in dataclasses.fields(a):
            same(getattr(a, f.name), getattr(b, f.name), f"{where}.{f.name}")
    else:
        assert type(a) is type(b) and a == b, (where, a, b)


def same_result(a: tn.NavResult, b: tn.NavResult) -> None:
    # Every field of the record, so that a field added to NavResult is checked too.
    for f in dataclasses.fields(tn.NavResult):
        same(getattr(a, f.name), getattr(b, f.name), f.name)


@pytest.fixture(scope="module")
def runs():
    """Runs that fill every log: movers (tracks), periodic replans (paths, replan log),
    unmapped walls (sensed cells), the map-only pure pursuit (empty DWA/MPC logs, no scans)
    and a footprint robot on a noisy, slipping plant."""
    quick = {"timeout": 12.0, "replan_period": 2.0}
    crossing = tn.scenarios.crossing(seed=0)
    walls = tn.scenarios.unmapped_walls(seed=0)
    box = tn.Robot(footprint=np.array([[-0.3, -0.2], [0.3, -0.2], [0.3, 0.2], [-0.3, 0.2]]))
    noisy = tn.PlantConfig(velocity_noise_std=0.02, slip_fraction=0.05)
    cases = {
        "movers": (crossing, tn.NavConfig(**quick)),
        "unmapped": (walls, tn.NavConfig(**quick)),
        "map_only": (walls, tn.NavConfig(architecture="astar", sensor=None, timeout=8.0)),
        "footprint": (
            tn.scenarios.seed(),
            tn.NavConfig(robot=box, plant=noisy, seed=3, timeout=6.0, sensor=tn.Lidar(beams=90)),
        ),
    }
    return {k: (sc, tn.Navigator(cfg).run(sc)) for k, (sc, cfg) in cases.items()}


@pytest.mark.parametrize("case", ["movers", "unmapped", "map_only", "footprint"])
def test_a_saved_run_loads_back_bit_for_bit(runs, case, tmp_path):
    scenario, result = runs[case]
    path = result.save(tmp_path / "run.npz")
    loaded = tn.load_result(path)
    same_result(result, loaded)
    assert loaded.scenario == scenario and loaded.config == result.config
    assert loaded.robot == result.robot and loaded.architecture == result.architecture
    # The metrics recomputed from the loaded logs are the run's own.
    again = tn.sim.metrics.compute(loaded, loaded.scenario, loaded.robot)
    same(json.loads(json.dumps(result.metrics)), json.loads(json.dumps(again)))
    assert tn.NavResult.load(path).reason == result.reason


def test_the_logs_are_really_filled(runs):
    """The fixture exercises what it says (else the round trip proves little)."""
    movers = runs["movers"][1]
    assert sum(len(ts) for _, ts in movers.tracks) > 0 and len(movers.replan_log) > 0
    assert len(movers.paths) > 1 and len(movers.fan) > 0 and movers.scans.size > 0
    assert len(runs["unmapped"][1].sensed) > 0
    assert runs["map_only"][1].dwa_trajectories == [] and runs["map_only"][1].scans.size == 0
    assert runs["footprint"][1].robot.footprint is not None


def test_the_file_is_an_npz_of_plain_arrays(runs, tmp_path):
    _, result = runs["movers"]
    path = result.save(tmp_path / "run.npz")
    with np.load(path, allow_pickle=False) as npz:
        assert all(npz[k].dtype != object for k in npz.files)
        header = json.loads(npz["header"].tobytes().decode("utf-8"))
        assert np.array_equal(npz["states"], result.states)
    assert header["format"] == "trinav-run" and header["format_version"] == runfile.FORMAT_VERSION
    assert header["trinav_version"] == tn.__version__
    assert set(header["fields"]) == {f.name for f in dataclasses.fields(tn.NavResult)}
    assert header["values"]["scenario"] == result.scenario.to_dict()


def rewrite(path, header_change=None, drop=None, replace=None, out=None):
    """A copy of the run file `path` with its header changed, a member dropped or replaced."""
    with np.load(path, allow_pickle=False) as npz:
        arrays = {k: npz[k] for k in npz.files}
    header = json.loads(arrays["header"].tobytes().decode("utf-8"))
    if header_change:
        header_change(header)
    arrays["header"] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
    if drop:
        del arrays[drop]
    if replace:
        arrays.update(replace)
    np.savez(out, **arrays)
    return out


@pytest.fixture(scope="module")
def saved(runs, tmp_path_factory):
    return runs["movers"][1].save(tmp_path_factory.mktemp("saved") / "run.npz")


def refused(path, *fragments):
    with pytest.raises(tn.RunFileError) as info:
        tn.load_result(path)
    assert isinstance(info.value, tn.InvalidInputError)
    text = str(info.value)
    assert str(path) in text, text
    for fragment in fragments:
        assert fragment in text, text
    return text


def test_another_format_version_is_refused(saved, tmp_path):
    def bump(h):
        h["format_version"] = runfile.FORMAT_VERSION + 1

    path = rewrite(saved, header_change=bump, out=tmp_path / "v2.npz")
    refused(path, f"format version {runfile.FORMAT_VERSION + 1}", "reads version")


def test_not_a_run_file_is_refused(tmp_path):
    text = tmp_path / "text.npz"
    text.write_text("hello")
    refused(text, "not an NPZ archive")
    other = tmp_path / "other.npz"
    np.savez(other, a=np.arange(3))
    refused(other, "no header")


def test_truncated_and_corrupted_files_are_refused(saved, tmp_path):
    data = saved.read_bytes()
    for cut in (len(data) // 2, len(data) - 30, 200):
        part = tmp_path / f"cut{cut}.npz"
        part.write_bytes(data[:cut])
        refused(part)
    # Flip bytes inside the compressed states: the zip's CRC (or inflate) catches it.
    with zipfile.ZipFile(io.BytesIO(data)) as zf:
        info = zf.getinfo("states.npy")
    start = info.header_offset + 30 + len(info.filename) + len(info.extra) + 40
    broken = bytearray(data)
    for k in range(start, start + 16):
        broken[k] ^= 0xFF
    bad = tmp_path / "flipped.npz"
    bad.write_bytes(bytes(broken))
    refused(bad, "damaged")


def test_missing_or_reshaped_arrays_are_refused(saved, tmp_path):
    refused(rewrite(saved, drop="states", out=tmp_path / "a.npz"), "'states' is missing")
    wrong = {"states": np.zeros((3, 4))}
    refused(rewrite(saved, replace=wrong, out=tmp_path / "b.npz"), "'states'", "header says")

    def lie(h):  # the header agrees with the bad shape: the layout check refuses it
        h["arrays"]["states"] = ["<f8", [3, 4]]

    both = rewrite(saved, header_change=lie, replace=wrong, out=tmp_path / "c.npz")
    refused(both, "states has shape (3, 4)")


def test_an_array_header_larger_than_its_member_is_refused_before_allocating(saved, tmp_path):
    """A member whose .npy header claims 10^15 elements is refused without reading it."""
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        buf, {"descr": "<f8", "fortran_order": False, "shape": (10**15,)}
    )
    with zipfile.ZipFile(saved) as src, zipfile.ZipFile(tmp_path / "big.npz", "w") as dst:
        for info in src.infolist():
            body = buf.getvalue() if info.filename == "times.npy" else src.read(info)
            dst.writestr(info.filename, body)
    refused(tmp_path / "big.npz", "'times.npy' declares")


def test_classes_outside_trinav_are_not_rebuilt(saved, tmp_path):
    def evil(h):
        h["values"]["config"] = {"__class__": "os:system", "fields": {}}

    refused(rewrite(saved, header_change=evil, out=tmp_path / "e.npz"), "not of the trinav package")


def test_a_field_this_version_lacks_is_refused(saved, tmp_path):
    def extra(h):
        h["fields"]["from_the_future"] = "json"
        h["values"]["from_the_future"] = 1

    refused(rewrite(saved, header_change=extra, out=tmp_path / "f.npz"), "from_the_future")


def test_config_codec_round_trips_every_part():
    cfg = tn.NavConfig(
        architecture="dwa_mpc",
        robot=tn.Robot(radius=0.25, v_max=0.7),
        sensor=tn.Lidar(beams=180, fov=math.pi, noise_std=0.01, seed=4),
        mpc=tn.MPCConfig(horizon=3),
        pid=tn.VelocityControllerConfig(),
        dwa=tn.DWAConfig(n_v=7),
        movers="oracle",
        timeout=0.1 + 0.2,  # a float that is not its short decimal
    )
    back = runfile.decode(json.loads(json.dumps(runfile.encode(cfg))))
    assert back == cfg and back.timeout.hex() == cfg.timeout.hex()
    with pytest.raises(tn.InvalidInputError, match="cannot be saved"):
        runfile.encode(object())
