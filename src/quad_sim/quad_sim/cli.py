"""Command-line conventions shared by every CLI of the workspace."""
import argparse


class OneLineParser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line on stderr and exit code 2."""

    def error(self, message: str) -> None:
        """Print ``prog: error: message`` and exit with code 2."""
        self.exit(2, f'{self.prog}: error: {message}\n')
