"""Ctrl-C for the processes tests start, as a terminal's shell gives it."""

import signal


def ctrl_c_as_at_a_shell() -> None:
    """``preexec_fn`` of a child that a test sends SIGINT: the child starts with SIGINT at its default action, as
    from an interactive shell, even when the suite itself runs from a background job, which ignores SIGINT (and a
    Python child would inherit that and never see its Ctrl-C)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
