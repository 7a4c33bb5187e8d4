"""Installing a SIGINT (Ctrl-C) handler so that the previous one can always be put back."""

import signal


def set_sigint(handler):
    """Install ``handler`` for SIGINT and return what restores the previous one: the previous
    handler, or ``signal.SIG_DFL`` when it was not set from Python (``signal.signal`` then returns
    None, which it does not accept back). Main thread only, as ``signal.signal``."""
    previous = signal.signal(signal.SIGINT, handler)
    return signal.SIG_DFL if previous is None else previous
