"""python -m trainer: the entry point of the command line (trainer.cli.main)."""
import sys

from .cli.main import main

if __name__ == "__main__":
    sys.exit(main())
