"""Progress bars of the long commands (tqdm, on standard error).

One place for how a sweep shows its progress: points done, failed, rate and time left. The bar
is off when standard error is not a terminal unless asked for, so logs and tests stay clean.
"""

from __future__ import annotations

import sys
from typing import Any

from tqdm.auto import tqdm


def progress_bar(total: int, description: str, enabled: bool | None = None, **options: Any) -> tqdm:
    """A tqdm bar over ``total`` jobs, written to standard error.

    Parameters
    ----------
    total : int
        Jobs in the sweep.
    description : str
        Shown in front of the bar.
    enabled : bool, optional
        None (default) shows the bar only when standard error is a terminal.
    **options
        Passed on to :class:`tqdm.tqdm` (``initial`` for a resumed sweep, say).

    Returns
    -------
    tqdm.tqdm
        Use as a context manager; ``bar.set_postfix(failed=n)`` shows the failures.
    """
    disable = (not sys.stderr.isatty()) if enabled is None else not enabled
    return tqdm(total=total, desc=description, file=sys.stderr, disable=disable,
                unit="pt", dynamic_ncols=True, smoothing=0.1, **options)
