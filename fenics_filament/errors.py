"""Exceptions raised by fenics-filament before or during a run."""


class SceneError(ValueError):
    """A scene (or a parameter set) is invalid.

    The message always starts with the dotted name of the offending field,
    e.g. ``filament.length: must be > 0 (got -1.0)``.
    """

    def __init__(self, field: str, message: str):
        self.field, self.message = field, message
        super().__init__(f"{field}: {message}")

    def __reduce__(self):  # picklable, so that MPI can pass it between ranks
        return (self.__class__, (self.field, self.message))


class RunIncomplete(RuntimeError):
    """A run that stopped before every system finished (interrupted or failed).

    What is finished is kept (``systems/``), unfinished Brownian systems have
    checkpoints, and ``incomplete.json`` in ``out`` says what is left;
    ``--resume`` continues.
    """

    def __init__(self, status: str, message: str, out):
        self.status, self.message, self.out = status, message, out
        super().__init__(
            f"run {status} ({message or 'see incomplete.json'}); finished systems and "
            f"checkpoints kept in {out}, continue with --resume"
        )

    def __reduce__(self):
        return (self.__class__, (self.status, self.message, self.out))
