"""Errors that reach the user as one clear line."""


class ConfigError(ValueError):
    """A scenario value is invalid.

    The message names the field (dotted path), the value given and what is allowed,
    so the CLI can print it as one line and exit with code 2.
    """

    def __init__(self, field: str, value: object, allowed: str):
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{field}: got {value!r}; allowed: {allowed}")
