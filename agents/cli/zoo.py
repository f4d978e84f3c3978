"""``python -m agents.cli.zoo [--vec-env native] ARGS``: rl-zoo3's ``train`` (``python -m
rl_zoo3.train ARGS``), with the native vector env under ``--vec-env native``
(:func:`agents.zoo.zoo_train`). An error of the native env's set-up is one line
``error: ...`` on stderr and exit status 2."""

from __future__ import annotations

import sys
from collections.abc import Sequence

from agents.zoo import zoo_train


def main(argv: Sequence[str] | None = None) -> int:
    try:
        zoo_train(sys.argv[1:] if argv is None else argv)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
