"""`python -m secli` runs the command line."""

from secli.cli import main

if __name__ == "__main__":
    main()
