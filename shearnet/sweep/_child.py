"""Entry point of a point's child process: ``python -m shearnet.sweep._child TASK.json``
(a module of its own, so ``shearnet.sweep`` importing :mod:`.point` does not clash with runpy)."""
import sys

from shearnet.sweep.point import main

if __name__ == "__main__":
    sys.exit(main())
