"""Trial outcome and the paper's per-trial metrics (Sec. IV) from the true pose.

A trial ends at the first of: the goal reached (planar distance <= goal radius), "flipped"
(|roll| or |pitch| > `FailureConfig.flip_angle`), "stuck" (planar displacement over the last
`stuck_window` seconds below `stuck_distance`, judged once a full window has passed), or
"timeout" (time limit reached). `TrialJudge` is fed poses one at a time -- the simulator's monitor
uses it to stop a run early, and `EvaluateTrial` replays a log through the very same judge, so
online and offline verdicts agree.

A run that ends before any of these (cut short by `--duration`) is not a failure: its summary
says `failure: None, stopped: "duration"`, and FR does not count it.

Metrics: TT = time to reach the goal (s), DT = distance travelled, the planar path length of the
true trajectory until the goal (m). FR and AT are campaign-level (later).
"""

from __future__ import annotations

import collections
import dataclasses as dc

import numpy as np

from nauts_drake.scenario import FailureConfig

FAILURES = ("flipped", "stuck", "timeout")


@dc.dataclass
class TrialSummary:
    reached_goal: bool
    failure: str | None
    """None on success or when stopped early, else one of "flipped", "stuck", "timeout"."""
    time_s: float
    """Sim time at which the trial ended (goal reached, failure, or the end of the run)."""
    distance_m: float
    """Planar path length travelled until then."""
    stopped: str | None = None
    """"duration" when the run was cut short before any verdict (then failure is None)."""


class TrialJudge:
    """Incremental verdict on a trial from true poses [x, y, z, roll, pitch, yaw] at times t."""

    def __init__(self, goal: np.ndarray, goal_radius: float, time_limit: float,
                 failure: FailureConfig):
        self._goal = np.asarray(goal, float)[:2]
        self._goal_radius = goal_radius
        self._time_limit = time_limit
        self._failure = failure
        self._history: collections.deque[tuple[float, np.ndarray]] = collections.deque()
        self._last_xy: np.ndarray | None = None
        self._t0: float | None = None
        self.distance = 0.0
        self.time = 0.0
        self.verdict: str | None = None
        """None while running; "goal" or a failure name once decided (then it stays)."""

    def Observe(self, t: float, pose: np.ndarray) -> str | None:
        if self.verdict is not None:
            return self.verdict
        xy = np.asarray(pose[:2], float)
        if self._t0 is None:
            self._t0 = t
        if self._last_xy is not None:
            self.distance += float(np.linalg.norm(xy - self._last_xy))
        self._last_xy = xy
        self.time = t
        if np.linalg.norm(xy - self._goal) <= self._goal_radius:
            self.verdict = "goal"
        elif max(abs(pose[3]), abs(pose[4])) > self._failure.flip_angle:
            self.verdict = "flipped"
        elif self._IsStuck(t, xy):
            self.verdict = "stuck"
        elif t >= self._time_limit:
            self.verdict = "timeout"
        return self.verdict

    def _IsStuck(self, t: float, xy: np.ndarray) -> bool:
        self._history.append((t, xy))
        window = self._failure.stuck_window
        while len(self._history) > 1 and self._history[1][0] <= t - window:
            self._history.popleft()
        t_old, xy_old = self._history[0]
        if t - self._t0 < window or t - t_old < window - 1e-9:
            return False
        return float(np.linalg.norm(xy - xy_old)) < self._failure.stuck_distance

    def Finish(self, end_time: float) -> TrialSummary:
        """The verdict once the run has stopped at `end_time`: with none yet, a "timeout" if
        the run went on to the time limit (the last pose seen may fall just before it), else
        a run stopped early."""
        if self.verdict is None and end_time >= self._time_limit - 1e-9:
            self.verdict = "timeout"
        return self.Summary()

    def Summary(self) -> TrialSummary:
        """The verdict so far; with none yet, the run was stopped early ("duration")."""
        reached = self.verdict == "goal"
        failure = None if reached else self.verdict
        return TrialSummary(reached_goal=reached, failure=failure, time_s=self.time,
                            distance_m=self.distance,
                            stopped="duration" if self.verdict is None else None)


def EvaluateTrial(t: np.ndarray, true_pose: np.ndarray, goal: np.ndarray, goal_radius: float,
                  time_limit: float, failure: FailureConfig,
                  end_time: float | None = None) -> TrialSummary:
    """The verdict for a logged trial (t: (K,), true_pose: (K, 6)), same rules as online.

    `end_time` is when the simulation stopped (default: the last sample). A log with no verdict
    is a "timeout" if the run went on to the time limit (the logger's last sample may fall just
    before it), else a run stopped early (`stopped: "duration"`, no failure).
    """
    judge = TrialJudge(goal, goal_radius, time_limit, failure)
    for tk, pose in zip(t, true_pose, strict=True):
        if judge.Observe(float(tk), pose) is not None:
            break
    return judge.Finish(float(t[-1]) if end_time is None else end_time)
