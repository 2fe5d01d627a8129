"""Starting multiprocessing's forkserver with SIGINT blocked: shared by the experiment rig's
process pool (``floats.experiment.executors``) and the report's figure pool
(``floats.analysis.figures``). A leaf module: it imports nothing of floats."""

from __future__ import annotations


def start_forkserver() -> None:
    """Start the forkserver (POSIX only; the caller checks) unless it runs, with SIGINT blocked.

    The mask survives exec, as for the resource tracker, so a Ctrl-C while the forkserver
    imports its preload stays pending there and is dropped once it ignores SIGINT, instead of
    printing a traceback from it; workers forked from it inherit the mask. The calling process
    only delays its own Ctrl-C for the few milliseconds of the spawn. The resource tracker is
    started first: it unblocks SIGINT when it starts."""
    import signal
    from multiprocessing import forkserver, resource_tracker

    resource_tracker.ensure_running()
    can_mask = hasattr(signal, "pthread_sigmask")
    was = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT}) if can_mask else set()
    try:
        forkserver.ensure_running()
    finally:
        if can_mask and signal.SIGINT not in was:
            signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
