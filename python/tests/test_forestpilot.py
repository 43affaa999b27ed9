"""The Python module against the command line: the same inputs give the same numbers.

Run by CTest (python_forestpilot) with PYTHONPATH=build/python, FORESTPILOT=the command line and
FORESTPILOT_SOURCE_DIR=the source tree.
"""

import json
import os
import subprocess
import threading
import time

import numpy as np
import pytest

import forestpilot as fp

FORESTPILOT = os.environ.get("FORESTPILOT", "forestpilot")
LAMBDA = 10.0  # the ridge strength of the policies trained here


def cli(*args, cwd=None):
    return subprocess.run([FORESTPILOT, *map(str, args)], check=True, capture_output=True,
                          text=True, cwd=cwd).stdout


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    """An expert's flight, a policy trained on it, and that policy's own flight with frames. The
    ridge strength is fixed (LAMBDA): its search at d = 6099 is the command line's, tested in C++."""
    d = tmp_path_factory.mktemp("flights")
    cli("fly", "--world", "park", "--seed", "5", "--pilot", "expert", "--distance", "25",
        "--frames", "png", "--out", d / "expert.db")
    cli("train", "--data", d / "expert.db", "--out", d / "policy.json", "--lambda", LAMBDA, "--quiet")
    cli("fly", "--world", "park", "--seed", "8", "--policy", d / "policy.json", "--distance", "20",
        "--out", d / "policy.db")
    return d


def test_version_is_the_command_lines():
    assert f"forestpilot {fp.__version__}" == cli("--version").strip()


def test_layout_names_the_papers_groups():
    layout = fp.paper_layout()
    assert layout.dim == 6099 and layout.visual_dim == 6090 and layout.grid == (15, 7)
    assert layout.groups == ["radon", "structure_tensor", "laws", "flow", "command_history",
                             "drift", "yaw_deviation"]
    assert layout.group_size("radon") == 30 * 105
    names = layout.feature_names()
    assert len(names) == 6099 and names[0] == "radon[0]" and names[-1] == "yaw_deviation[0]"
    windows = layout.window_of_features()
    assert windows.shape == (6099,) and windows[0] == 0 and windows[-1] == -1
    assert json.loads(layout.to_json())["dim"] == 6099
    with pytest.raises(KeyError, match="no group 'colour'"):
        layout.offset("colour")


def test_features_of_numpy_frames_equal_the_command_lines(tmp_path):
    cli("sim", "render", "--world", "dense", "--seed", "2", "--seconds", "0.3", "--out", tmp_path)
    import PIL.Image  # frames as a user's numpy arrays: RGB files read, turned into BGR

    frames = [np.ascontiguousarray(np.asarray(PIL.Image.open(tmp_path / f"frame_0000{i}.png"))[:, :, ::-1])
              for i in range(2)]
    ex = fp.FeatureExtractor(grid=(15, 7))
    ex.compute(frames[0])
    mine = ex.compute(frames[1])
    theirs = json.loads(cli("features", tmp_path / "frame_00001.png", "--prev",
                            tmp_path / "frame_00000.png", "--format", "json"))
    assert mine.dtype == np.float32 and mine.shape == (ex.layout.visual_dim,)
    np.testing.assert_array_equal(mine, np.asarray(theirs["values"][: ex.layout.visual_dim],
                                                   dtype=np.float32))
    ex.reset()  # a new flight: no flow from the previous frame
    flow = ex.layout.offset("flow")
    assert np.all(ex.compute(frames[1])[flow:flow + 5] == 0)


def test_frames_of_the_wrong_kind_are_refused_with_the_fix():
    ex = fp.FeatureExtractor()
    with pytest.raises(ValueError, match="HxWx3 uint8"):
        ex.compute(np.zeros((240, 320, 3), np.float32))
    with pytest.raises(ValueError, match="HxWx3 uint8"):
        ex.compute(np.zeros((240, 320), np.uint8))
    with pytest.raises(ValueError, match="ascontiguousarray"):
        ex.compute(np.zeros((240, 640, 3), np.uint8)[:, ::2])
    with pytest.raises(fp.Error, match="a larger image"):
        ex.compute(np.zeros((8, 8, 3), np.uint8))


def test_the_environment_flies_the_command_lines_flight(work):
    """SimEnv(seed=5) flown by its expert_action is `fly --seed 5 --pilot expert` frame for frame."""
    recorded = fp.Recording(work / "expert.db").read()
    env = fp.SimEnv(world="park", distance_m=25)
    obs, info = env.reset(seed=5)
    features, actions = [obs["features"]], []
    rewards = 0.0
    while True:
        actions.append(info["expert_action"])
        obs, reward, terminated, truncated, info = env.step(actions[-1])
        features.append(obs["features"])
        rewards += reward
        if terminated or truncated:
            break
    assert truncated and not terminated and info["distance_m"] >= 25
    assert len(features) == len(recorded["features"])
    np.testing.assert_array_equal(np.stack(features), recorded["features"])
    np.testing.assert_array_equal(np.array(actions), recorded["commands"][:-1])
    np.testing.assert_array_equal(np.array(actions), recorded["labels"][:-1])
    assert obs["frame"].shape == (240, 320, 3) and obs["frame"].dtype == np.uint8
    assert rewards == pytest.approx(info["distance_m"] - 10.0 * info["collision_count"])
    x, y = info["pose"]["x_m"], info["pose"]["y_m"]
    np.testing.assert_allclose(recorded["poses"][-1][:2], [x, y])
    with pytest.raises(ValueError, match="call reset"):
        env.step(0.0)


def test_the_environment_refuses_bad_actions_and_repeats_a_seed():
    env = fp.SimEnv(world="park", distance_m=5)
    with pytest.raises(ValueError, match="call reset"):
        env.step(0.0)
    first, _ = env.reset(seed=11)
    with pytest.raises(ValueError, match="finite"):
        env.step(float("nan"))
    a, *_ = env.step(np.array([0.4], np.float32))
    again, _ = env.reset(seed=11)
    b, *_ = env.step(0.4)
    np.testing.assert_array_equal(first["frame"], again["frame"])
    np.testing.assert_array_equal(a["features"], b["features"])
    assert env.action_space.contains(np.array([0.5], np.float32))
    assert env.camera["width"] == 320 and env.camera["rate_hz"] == 15
    assert b["time_s"] == pytest.approx(env.control_period_s)  # one control step


def test_a_policy_predicts_the_commands_it_flew(work):
    policy = fp.load_policy(str(work / "policy.json"))
    assert policy.format == "forestpilot-linear-model" and policy.layout == fp.paper_layout()
    assert policy.camera["width"] == 320
    flight = fp.Recording(work / "policy.db").read()
    flown = ~flight["intervention"]
    batch = policy.predict(flight["features"])
    np.testing.assert_allclose(batch[flown], flight["policy_commands"][flown], atol=1e-6)
    one = policy.predict(flight["features"][0])
    assert one == pytest.approx(flight["policy_commands"][0], abs=1e-6)
    shares, offset = policy.contributions(flight["features"][0])
    assert shares.sum() + offset == pytest.approx(np.clip(shares.sum() + offset, -1, 1))
    with pytest.raises(ValueError, match="6099 values"):
        policy.predict(np.zeros(10, np.float32))
    with pytest.raises(fp.Error, match="missing.json"):
        fp.load_policy(str(work / "missing.json"))


def test_training_writes_the_command_lines_model(work, tmp_path):
    summary = fp.train([str(work / "expert.db")], str(tmp_path / "policy.json"), lambda_=LAMBDA)
    assert summary["samples"] > 100 and summary["lambda"] > 0
    assert (tmp_path / "policy.json").read_bytes() == (work / "policy.json").read_bytes()
    with pytest.raises(fp.Error, match="nothing.db"):
        fp.train([str(tmp_path / "nothing.db")], str(tmp_path / "p.json"))


def test_a_cnn_policy_is_torchscript_that_torch_loads_and_predicts_the_same_commands(work, tmp_path):
    import torch  # Debian's python3-torch, installed by scripts/setup-debian.sh

    path = tmp_path / "cnn.pt"
    options = {"epochs": 2, "width": 48, "height": 27, "channels": 8, "threads": 1}
    cli("train", "--data", work / "expert.db", "--out", path, "--learner", "cnn",
        "--learner-options", json.dumps(options), "--quiet")
    # the module trains the same file, byte for byte (torch names the archive's folder after the
    # file, so the same name in another directory)
    (tmp_path / "py").mkdir()
    summary = fp.train([str(work / "expert.db")], str(tmp_path / "py" / "cnn.pt"), learner="cnn",
                       learner_options=options)
    assert summary["learner"] == "cnn" and summary["samples"] > 100
    assert (tmp_path / "py" / "cnn.pt").read_bytes() == path.read_bytes()
    policy = fp.load_policy(str(path))
    assert policy.format == "forestpilot-cnn" and policy.sees_frame
    assert policy.camera["width"] == 320
    rec = fp.Recording(work / "expert.db")
    net = torch.jit.load(str(path))
    compared = 0
    for batch in rec.batches():
        for i in range(0, len(batch["features"]), 7):
            frame = rec.frame_image(batch["segment_id"], int(batch["frame_index"][i]))
            features = batch["features"][i]
            image, inputs = policy.network_input(features, frame)
            assert image.shape == (1, 27, 48) and inputs.shape == (9,)
            with torch.no_grad():
                theirs = net(torch.from_numpy(image)[None], torch.from_numpy(inputs)[None])
            ours = policy.predict(features, frame=frame)
            assert ours == pytest.approx(float(np.clip(theirs.item(), -1, 1)), abs=1e-5)
            compared += 1
    assert compared > 10
    with pytest.raises(ValueError, match="pass frame="):
        policy.predict(features)
    # forestpilot's header is the archive's extra file; a network that does not take the input
    # it states is a one-line error naming the file
    extra = {"forestpilot.json": ""}
    torch.jit.load(str(path), _extra_files=extra)
    header = json.loads(extra["forestpilot.json"])
    assert header["format"] == "forestpilot-cnn" and header["version"] == 1
    assert header["input"]["width"] == 48 and header["architecture"]["name"] == "resnet8"
    header["input"]["width"] = 96
    torch.jit.save(net, str(tmp_path / "mismatched.pt"),
                   _extra_files={"forestpilot.json": json.dumps(header)})
    with pytest.raises(fp.Error, match=r"mismatched\.pt: .*input the network was not built for"):
        fp.load_policy(str(tmp_path / "mismatched.pt"))


def test_a_cnn_on_two_frames_and_bins_takes_the_previous_frame_as_torch_does(work, tmp_path):
    import torch

    path = tmp_path / "two.pt"
    # on bins with continuity too: torch's steer() is the command forestpilot flies, given the
    # previous command (the first flight feature, command_history's 0.1 s average)
    fp.train([str(work / "expert.db")], str(path), learner="cnn",
             learner_options={"epochs": 1, "width": 48, "height": 27, "channels": 8,
                              "threads": 1, "colour": True, "previous_frame": True, "bins": 11,
                              "continuity": 1.0})
    policy = fp.load_policy(str(path))
    assert policy.sees_frame and policy.sees_previous_frame
    net = torch.jit.load(str(path))
    assert net.logits(torch.zeros(2, 6, 27, 48), torch.zeros(2, 9)).shape == (2, 11)
    rec = fp.Recording(work / "expert.db")
    batch = next(iter(rec.batches()))
    segment = batch["segment_id"]
    frame = rec.frame_image(segment, int(batch["frame_index"][5]))
    previous = rec.frame_image(segment, int(batch["frame_index"][4]))  # the step before
    assert frame is not None and previous is not None
    features = batch["features"][5]
    image, inputs = policy.network_input(features, frame, previous=previous)
    assert image.shape == (6, 27, 48)  # the frame's BGR, then the previous one's
    previous_command = torch.tensor([float(features[-9])])  # the layout ends in the 9 flight features
    with torch.no_grad():
        theirs = net.steer(torch.from_numpy(image)[None], torch.from_numpy(inputs)[None],
                           previous_command)
    ours = policy.predict(features, frame=frame, previous=previous)
    assert ours == pytest.approx(float(np.clip(theirs.item(), -1, 1)), abs=1e-5)
    # a flight's first step has no previous frame: the frame is read twice
    first, _ = policy.network_input(features, frame)
    np.testing.assert_array_equal(first[:3], first[3:])
    assert policy.predict(features, frame=frame) == policy.predict(features, frame=frame,
                                                                    previous=frame)


def test_a_recording_reads_one_segment_at_a_time(work):
    rec = fp.Recording(work / "policy.db")
    assert rec.world == "park" and rec.seed == 8 and rec.camera["rate_hz"] == 15
    segments = rec.segments()
    batches = list(rec.batches())
    assert len(batches) == len(segments) and len(rec) == sum(s["frames"] for s in segments)
    for s, b in zip(segments, batches):
        assert b["features"].shape == (s["frames"], 6099) and b["features"].dtype == np.float32
        assert b["segment_id"] == s["segment_id"] and b["pilot"] == "policy"
        assert np.all(np.diff(b["frame_index"]) > 0)
    whole = rec.read()
    np.testing.assert_array_equal(whole["features"], np.concatenate([b["features"] for b in batches]))
    assert not np.isnan(whole["labels"]).any()  # the expert labelled every frame
    assert np.isnan(rec.read(label_source="human")["labels"]).all()
    none = rec.read(iterations=[9])  # nothing selected: the same keys and types, empty
    assert set(none) == set(whole) and none["features"].shape == (0, 6099)
    assert all(none[k].dtype == whole[k].dtype for k in whole)
    assert not np.isnan(whole["poses"]).any()
    assert rec.label_sources() == ["expert"]
    assert rec.frame_image(segments[0]["segment_id"], 0) is None  # flown without --frames
    image = fp.Recording(work / "expert.db").frame_image(1, 0)
    assert image.shape == (240, 320, 3)
    with pytest.raises(fp.Error, match="absent.db"):
        fp.Recording(work / "absent.db")


def test_threads_may_share_an_environment():
    """Two threads stepping one environment wait for each other instead of racing."""
    env = fp.SimEnv(world="park", distance_m=1000)
    env.reset(seed=2)
    errors = []

    def fly():
        try:
            for _ in range(30):
                obs, *_ = env.step(0.1)
                assert obs["features"].shape == (6099,)
        except Exception as e:  # noqa: BLE001 (reported below)
            errors.append(e)

    threads = [threading.Thread(target=fly) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    obs, *_ = env.step(0.0)
    assert obs["time_s"] == pytest.approx(61 * env.control_period_s)


def test_the_gil_is_released_while_features_are_computed():
    """Another Python thread runs while a large frame's features are computed."""
    ex = fp.FeatureExtractor()
    frame = np.random.default_rng(0).integers(0, 255, (1440, 2560, 3), dtype=np.uint8)
    ticks, stop = [], threading.Event()

    def count():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    time.sleep(0.01)
    start = time.perf_counter()
    ex.compute(frame)
    end = time.perf_counter()
    stop.set()
    t.join()
    during = [x for x in ticks if start + 0.005 < x < end - 0.005]
    assert end - start > 0.05, "the frame was too quick to tell"
    assert len(during) >= 3, f"no other thread ran during the {end - start:.3f} s call"


def test_fitting_arrays_gives_the_model_training_a_recording_gives(work, tmp_path):
    data = fp.Recording(work / "expert.db").read()
    summary = fp.fit(data["features"], data["labels"], data["flight_id"], str(tmp_path / "fit.json"),
                     lambda_=LAMBDA, camera=fp.Recording(work / "expert.db").camera)
    fitted = json.loads((tmp_path / "fit.json").read_text())
    trained = json.loads((work / "policy.json").read_text())
    assert summary["samples"] == len(data["labels"])
    for key in ("weights", "bias", "lambda", "normalization", "camera", "layout"):
        assert fitted[key] == trained[key], key
    with pytest.raises(ValueError, match="6099"):
        fp.fit(np.zeros((3, 5), np.float32), np.zeros(3), np.zeros(3), str(tmp_path / "x.json"))
