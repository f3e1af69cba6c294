"""Resumable training: a run's state saved atomically beside its output (OUT.resume), so a run
killed at any point goes on from its last save when the same command is given again, and a
time budget (--minutes) spans all the runs of one training, not each run. The state stays after
the training ends: the same command with a larger --minutes trains on from there."""
import os
import time

import torch


def state_path(out):
    return out + ".resume"


def save(out, state):
    """Writes the state under a temporary name and renames it: a kill never leaves half a file."""
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    tmp = state_path(out) + ".tmp"
    torch.save(state, tmp)
    os.replace(tmp, state_path(out))


def load(out, want):
    """The saved state of this run, or None. want: settings the state must have been made with
    (a resume under other data or settings would mix two trainings, so it is refused)."""
    p = state_path(out)
    if not out or not os.path.exists(p):
        return None
    st = torch.load(p)
    diff = {k: (st.get("settings", {}).get(k), v) for k, v in want.items() if st.get("settings", {}).get(k) != v}
    if diff:
        raise SystemExit("%s: made with other settings %s; delete it to start afresh" % (p, diff))
    return st


class Clock:
    """Seconds of training over every run (what earlier runs spent plus this run's)."""

    def __init__(self, before=0.0):
        self.before, self.t0 = float(before), time.time()

    def elapsed(self):
        return self.before + time.time() - self.t0


def rng_state(rng):
    return {"numpy": rng.bit_generator.state, "torch": torch.get_rng_state()}


def set_rng_state(rng, s):
    rng.bit_generator.state = s["numpy"]
    torch.set_rng_state(s["torch"])
