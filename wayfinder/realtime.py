"""Real-time scheduling for the safety path (the helmet's routers, sonar, guidance, audio) and, below it, depth.

On a shared or busy computer a warning waits for a CPU behind whatever else runs: measured on a 2-core machine at
load 2-6, a sonar sweep took up to 9 ms (p99) from the simulator to its subscriber through the helmet's router.
Threads under SCHED_RR take a CPU from every normal one as soon as they wake. A service run with
WF_RT_PRIORITY enters it before it opens the bus, so zenoh's threads, created then, inherit it, as do the threads
the service starts; a thread doing bulk work (the simulator's rendering) leaves it. The kernel keeps 5 % of every
CPU for normal threads (kernel.sched_rt_runtime_us), so a runaway real-time thread slows the rest, not stops it.
"""

from __future__ import annotations

import contextlib
import os

# The safety path's priority (compose's WF_RT_PRIORITY): above every normal thread, below the kernel's interrupt
# threads (50).
SAFETY_PRIORITY = 10
# Depth's, on a rig: below the safety path, above every normal thread, so detection and segmentation, started by the
# same frame, wait for its obstacles, not it for their work (on 2 cores with both beside it, a frame's obstacles took
# p50 44 / p95 64 ms without, 24 / 34 ms with, bench/perception.py; a nicer detection barely helped).
DEPTH_PRIORITY = 5


def enter(priority: int, whole_process: bool = False) -> str | None:
    """Put the calling thread (or every thread of the process), and the threads started from it from now on, under
    SCHED_RR at `priority`; None when done, else why not, in one line (no CAP_SYS_NICE or RLIMIT_RTPRIO:
    `ulimits: rtprio` in compose)."""
    try:
        _schedule(os.SCHED_RR, priority, whole_process)
    except OSError as exc:
        return f"real-time priority {priority} refused ({exc.strerror}): needs CAP_SYS_NICE or RLIMIT_RTPRIO"
    return None


def leave(whole_process: bool = False) -> None:
    """Put the calling thread (or every thread of the process) back under normal scheduling, and the threads
    started from it from now on."""
    _schedule(os.SCHED_OTHER, 0, whole_process)


def _schedule(policy: int, priority: int, whole_process: bool) -> None:
    for tid in _threads() if whole_process else [0]:
        with contextlib.suppress(ProcessLookupError):  # a thread that ended meanwhile
            os.sched_setscheduler(tid, policy, os.sched_param(priority))


def lower(nice: int) -> None:
    """Every thread of the process at niceness `nice`, and the threads started from them from now on (Linux keeps a
    niceness per thread): under load, the CPU goes to normal threads first. A thread already nicer stays so (only
    root may lower a niceness)."""
    for tid in _threads():
        with contextlib.suppress(ProcessLookupError):
            os.setpriority(os.PRIO_PROCESS, tid, max(nice, os.getpriority(os.PRIO_PROCESS, tid)))


def _threads() -> list[int]:
    return [int(t) for t in os.listdir("/proc/self/task")]
