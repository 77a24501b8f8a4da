"""The package's exception types.

Every error a user can cause (a bad file, a bad config value) is raised as one of these, at
the place the bad value enters, with a message that names the file, the field and the value.
"""


class CgsimError(Exception):
    """Base class of all cgsim errors; the CLI prints these without a traceback."""


class MapFormatError(CgsimError):
    """A map file is unreadable, truncated, mis-sized or has a bad header/field."""


class ConfigError(CgsimError):
    """A preset or config has an unknown key, a missing field or an out-of-range value."""


class WorldError(ConfigError):
    """A world is inconsistent, e.g. its start or goal lies inside an obstacle or off the map."""


class CheckpointError(CgsimError):
    """A predictor checkpoint is missing or corrupt."""


class LogFormatError(CgsimError):
    """A log file is corrupt, truncated beyond recovery or not a cgsim MCAP file."""


class FileBusyError(CgsimError):
    """Another process is writing the file (it holds the file's lock: ``cgsim.locks``)."""
