"""Exceptions raised by fenics-filament before or during a run."""


class SceneError(ValueError):
    """A scene (or a parameter set) is invalid.

    The message always starts with the dotted name of the offending field,
    e.g. ``filament.length: must be > 0 (got -1.0)``.
    """

    def __init__(self, field: str, message: str):
        self.field = field
        super().__init__(f"{field}: {message}")
