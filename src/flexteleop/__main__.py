"""``python -m flexteleop``: the ``flexteleop`` command (flexteleop.cli.main)."""

from flexteleop.cli.main import main

if __name__ == "__main__":
    main()
