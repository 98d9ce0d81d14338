"""What every example shares: the ``--out`` option and the ``measured | analytic`` line.

Not an example itself (``tests/examples`` skips files starting with ``_``). Each script
does::

    from _common import check, output_dir

    out = output_dir(__doc__)   # --out DIR (kept), or a temporary folder removed at exit
    ...
    check("label", measured, analytic, "m", kind="abs")
    fig.savefig(out / "name.png", dpi=90)
"""

from __future__ import annotations

import argparse
import atexit
import shutil
import tempfile
from pathlib import Path


def check(label: str, measured: float, analytic: float, unit: str, *, kind: str = "rel",
          digits: int = 10) -> None:
    """Print ``label: measured M unit | analytic A unit | rel.|abs. diff D``.

    ``kind="rel"`` divides the difference by ``|analytic|``; ``"abs"`` prints it in
    ``unit`` (for values whose analytic value is 0, or where an absolute bound is the
    natural statement).
    """
    diff = abs(measured - analytic)
    if kind == "rel":
        diff /= abs(analytic)
    print(f"{label}: measured {measured:.{digits}g} {unit} | analytic {analytic:.{digits}g} "
          f"{unit} | {kind}. diff {diff:.1e}")


def parse_out(doc: str | None) -> Path | None:
    """The script's ``--out DIR`` (None when not given); ``doc``'s first line is its help."""
    parser = argparse.ArgumentParser(description=(doc or "").strip().splitlines()[0])
    parser.add_argument("--out", type=Path, default=None,
                        help="folder for the PNG (kept); default: a temporary folder "
                             "removed at exit")
    return parser.parse_args().out


def output_dir(doc: str | None) -> Path:
    """The ``--out`` folder (created, kept), or a temporary one removed at exit.

    Without ``--out`` the script still writes its files (so every line of it runs), into
    a ``flexteleop-example-*`` folder in the temporary directory that is deleted when the
    interpreter exits (normally or by an exception); one printed line says so.
    """
    out = parse_out(doc)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        return out
    tmp = Path(tempfile.mkdtemp(prefix="flexteleop-example-"))

    def _remove() -> None:
        shutil.rmtree(tmp, ignore_errors=True)
        print(f"no --out given: the files were written to {tmp} and removed at exit "
              "(pass --out DIR to keep them)")

    atexit.register(_remove)
    return tmp
