"""NSGA-II tuning of the controller FMU's start parameters through the co-simulation master."""


class Interrupted(Exception):
    """SIGINT or SIGTERM stopped a run; the message says what the checkpoint holds and how to go on.
    Here, not in tuning.command, so that the CLI can catch it without importing pymoo and pyplot."""

    def __init__(self, message: str, signum: int):
        super().__init__(message)
        self.exit_code = 128 + signum
