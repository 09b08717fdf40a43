"""``python -m scoutgcs``: the same command line as the ``scoutgcs`` console script."""

from scoutgcs.cli import run

if __name__ == "__main__":
    run()
