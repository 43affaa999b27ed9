"""forestpilot: monocular reactive flight for small drones (Ross et al., ICRA 2013).

The C++ library of the `forestpilot` command line, from Python (docs/python.md):

    import forestpilot as fp
    env = fp.SimEnv(world="park", distance_m=50)
    obs, info = env.reset(seed=1)
    while True:                                      # the simulated expert flies
        obs, reward, terminated, truncated, info = env.step(info["expert_action"])
        if terminated or truncated:
            break
    policy = fp.load_policy("policy.json")
    command = policy.predict(obs["features"])

Frames are HxWx3 uint8 numpy arrays in BGR order (as OpenCV gives them); feature vectors are
float32 arrays in the layout's order; commands are lateral, in [-1, 1], positive to the left.
"""

import numpy as _np

from ._forestpilot import (  # noqa: F401  (the public API)
    Error,
    FeatureExtractor,
    FeatureLayout,
    Policy,
    __version__,
    fit,
    load_policy,
    paper_layout,
    train,
)
from . import _forestpilot

__all__ = ["Box", "Error", "FeatureExtractor", "FeatureLayout", "Policy", "Recording", "SimEnv",
           "__version__", "fit", "load_policy", "paper_layout", "train"]


class Box:
    """A box of real values, as gymnasium.spaces.Box describes one (no Gymnasium needed)."""

    def __init__(self, low, high, shape, dtype):
        self.low = _np.full(shape, low, dtype=dtype)
        self.high = _np.full(shape, high, dtype=dtype)
        self.shape = tuple(shape)
        self.dtype = _np.dtype(dtype)

    def sample(self, rng=None):
        rng = rng if rng is not None else _np.random.default_rng()
        return rng.uniform(self.low, self.high).astype(self.dtype)

    def contains(self, x):
        x = _np.asarray(x)
        return x.shape == self.shape and bool(_np.all(x >= self.low) and _np.all(x <= self.high))

    def __repr__(self):
        return f"Box({self.low.min()}, {self.high.max()}, {self.shape}, {self.dtype})"


class SimEnv:
    """The embedded forest simulator as an environment in the Gymnasium API's shape.

    `reset(seed=S)` starts the flight `forestpilot fly --world W --seed S --distance D` flies
    (the same world, start line and noise), so the same actions give the same frames and features
    as the command line. Each `step(action)` is one control step (1/rate of the camera).

    observation: {"frame": HxWx3 uint8 BGR, "features": float32 (layout.dim, the full vector
                  fly() computes: visual and flight features), "lateral_velocity_mps",
                  "yaw_deviation_rad" (the navdata), "time_s"}
    reward:      metres flown along the line in the step, minus `collision_penalty` per collision
    terminated:  an arena flight reached its goal
    truncated:   the distance is flown, or the time limit (3 x distance / speed + 10 s) passed
    info:        {"distance_m", "collisions" (of this step: obstacle_id, kind, x_m, y_m),
                  "collision_count", "pose" (x_m, y_m, yaw_rad; ground truth), "segment",
                  "step", "expert_action" (the simulated expert's command for this observation,
                  with expert=True)}

    A collision does not end the flight: the vehicle is put back further along the line (a new
    segment), as in the paper's tethered flights and in `forestpilot fly`.
    """

    metadata = {"render_modes": []}
    render_mode = None

    def __init__(self, world="park", distance_m=100.0, grid=(15, 7), flow="dis", expert=True,
                 collision_penalty=10.0):
        self._env = _forestpilot._SimEnv(world=world, distance_m=distance_m, grid=tuple(grid),
                                          flow=flow, expert=expert,
                                          collision_penalty=collision_penalty)
        self.layout = self._env.layout
        self.action_space = Box(-1.0, 1.0, (1,), _np.float32)
        self.observation_space = None  # a dict of arrays whose frame size comes with the world
        self.np_random = None

    def reset(self, *, seed=None, options=None):
        """Starts a flight; `seed` chooses the world and the flight (default: the last one, 0 at
        first). Returns (observation, info)."""
        if options:
            raise ValueError("SimEnv.reset takes no options; pass world and distance_m to SimEnv()")
        if seed is not None:
            self.np_random = _np.random.default_rng(seed)
        return self._env.reset(seed)

    def step(self, action):
        """One control step with the lateral command `action` (a number or a 1-element array,
        clipped to [-1, 1]). Returns (observation, reward, terminated, truncated, info)."""
        value = float(_np.asarray(action, dtype=_np.float64).reshape(-1)[0]) \
            if _np.ndim(action) else float(action)
        return self._env.step(value)  # a NaN or infinite action is a ValueError there

    @property
    def camera(self):
        return self._env.camera

    @property
    def control_period_s(self):
        return self._env.control_period_s

    def close(self):
        self._env = None


class Recording:
    """A flight recording (SQLite, docs/recordings.md) read into numpy arrays.

    `batches()` reads one segment at a time (never the whole file); `read()` concatenates them.
    Each batch is a dict: features (n x dim float32), labels (of `label_source`, NaN where a frame
    has none), commands (executed), policy_commands (NaN when no policy flew), time_s,
    frame_index, intervention (bool), collision_obstacle (-1: none), poses (n x 3: x_m, y_m,
    yaw_rad; NaN without ground truth), and segment_id, flight_id, iteration, pilot (one value
    per batch; per row in `read()`, pilot aside).
    """

    def __init__(self, path):
        self.path = str(path)
        self._rec = _forestpilot._Recording(self.path)
        self.layout = self._rec.layout
        run = self._rec.run()
        self.world, self.seed, self.camera = run["world"], run["seed"], run["camera"]

    def segments(self):
        return self._rec.segments()

    def label_sources(self):
        return self._rec.label_sources()

    def __len__(self):
        return sum(s["frames"] for s in self.segments())

    def batches(self, label_source="expert", iterations=None):
        for s in self.segments():
            if iterations is not None and s["iteration"] not in iterations:
                continue
            batch = self._rec.read_segment(s["segment_id"], label_source)
            for key in ("segment_id", "flight_id", "iteration", "pilot"):
                batch[key] = s[key]
            yield batch

    def read(self, label_source="expert", iterations=None):
        """Every frame at once (the arrays of all batches, concatenated)."""
        parts = list(self.batches(label_source, iterations))
        if not parts:  # nothing selected: the same arrays, empty
            empty = {"features": _np.zeros((0, self.layout.dim), _np.float32),
                     "poses": _np.zeros((0, 3)), "intervention": _np.zeros(0, bool)}
            for key in ("labels", "commands", "policy_commands", "time_s"):
                empty[key] = _np.zeros(0)
            for key in ("frame_index", "collision_obstacle", "segment_id", "flight_id", "iteration"):
                empty[key] = _np.zeros(0, _np.int64)
            return empty
        keys = ["features", "labels", "commands", "policy_commands", "time_s", "frame_index",
                "intervention", "collision_obstacle", "poses"]
        out = {k: _np.concatenate([p[k] for p in parts]) for k in keys}
        for key in ("segment_id", "flight_id", "iteration"):
            out[key] = _np.concatenate(
                [_np.full(len(p["labels"]), p[key], _np.int64) for p in parts])
        return out

    def frame_image(self, segment_id, frame_index):
        """The stored camera frame (HxWx3 uint8 BGR), or None when the frame has none."""
        return self._rec.frame_image(segment_id, frame_index)
