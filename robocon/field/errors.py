"""The one error a bad field description raises."""


class FieldError(ValueError):
    """A field file is malformed; the message names the key path and the problem."""

    def __init__(self, key: str, problem: str):
        super().__init__(f"{key}: {problem}")
        self.key = key
        self.problem = problem
