"""``python -m fdlab``: the same command line as ``fdlab``."""

from fdlab.cli import main

if __name__ == "__main__":
    main()
