"""Error hierarchy of mavsurv.

Every error the library raises on purpose derives from :class:`MavsurvError`.
Each class carries the process exit code the CLI uses for it: 2 for bad input
(a malformed map, a corrupt mission file, a bad address), 1 for failures at run
time (a vehicle that NACKs or goes silent).  The library never prints or exits;
``mavsurv.cli`` maps these to one line on stderr in one place.
"""

from __future__ import annotations


class MavsurvError(Exception):
    """Root of all mavsurv errors."""

    exit_code: int = 1


class InputError(MavsurvError):
    """Bad input given by the user (files, options): exit code 2."""

    exit_code = 2


class MapError(InputError):
    """A map file (``map.yaml``) that cannot be used.

    Args:
        field: the map field at fault, e.g. ``"targets[1].cell"``.
        message: what is wrong with it.
        path: the file, when known.
    """

    def __init__(self, field: str, message: str, path: str | None = None) -> None:
        self.field = field
        self.message = message
        self.path = path
        where = f"{path}: " if path else ""
        super().__init__(f"{where}field '{field}': {message}")


class PlanFormatError(InputError):
    """A mission file (.plan, .waypoints, route.json, ...) that cannot be read.

    Args:
        path: the file.
        message: what is wrong.
        item: the item (or line) at fault, when known.
    """

    def __init__(self, path: str, message: str, item: str | int | None = None) -> None:
        self.path = path
        self.message = message
        self.item = item
        at = f" (item {item})" if item is not None else ""
        super().__init__(f"{path}{at}: {message}")


class AddressError(InputError):
    """A malformed connection address such as ``--udp nohost``."""


class LinkError(MavsurvError):
    """A MAVLink link failed at run time: exit code 1."""


class LinkTimeout(LinkError):
    """The vehicle did not answer in time.

    Args:
        op: what was being done ("heartbeat", "upload", "download", ...).
        address: the peer address, for the message.
        seq: the item being transferred, when relevant.
    """

    def __init__(self, op: str, address: str = "", seq: int | None = None, detail: str = "") -> None:
        self.op = op
        self.address = address
        self.seq = seq
        text = f"timeout during {op}"
        if address:
            text += f" at {address}"
        if seq is not None:
            text += f" (item {seq})"
        if detail:
            text += f": {detail}"
        super().__init__(text)


class MissionRejected(LinkError):
    """The vehicle answered a mission transfer with a MISSION_ACK error.

    Args:
        result: the MAV_MISSION_RESULT name, e.g. ``"MAV_MISSION_NO_SPACE"``.
        op: the operation ("upload", "download", "clear").
    """

    def __init__(self, result: str, op: str, detail: str = "") -> None:
        self.result = result
        self.op = op
        extra = f": {detail}" if detail else ""
        super().__init__(f"vehicle rejected {op} with {result}{extra}")


class CommandRejected(LinkError):
    """A COMMAND_LONG/COMMAND_INT answered with a MAV_RESULT other than ACCEPTED."""

    def __init__(self, command: str, result: str, detail: str = "") -> None:
        self.command = command
        self.result = result
        extra = f": {detail}" if detail else ""
        super().__init__(f"vehicle refused {command} with {result}{extra}")


class VerifyError(LinkError):
    """The mission read back from the vehicle differs from the one uploaded."""


class DependencyNotInstalled(MavsurvError):
    """An optional dependency (e.g. mavsdk) is missing."""
