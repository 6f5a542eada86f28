"""Typed protocol errors raised by the codec.

Every error names the bus, message and signal involved so that a node can log a
useful line and carry on: a malformed frame never takes a node down.
"""


class ProtocolError(Exception):
    """Base class of every error the codec raises."""


class UnknownFrameError(ProtocolError):
    def __init__(self, bus: str, arbitration_id: int, is_extended: bool):
        self.bus = bus
        self.arbitration_id = arbitration_id
        self.is_extended = is_extended
        width = 8 if is_extended else 3
        super().__init__(f"{bus}: unknown frame id 0x{arbitration_id:0{width}X}")


class UnknownMessageError(ProtocolError):
    def __init__(self, bus: str, name: str):
        self.bus = bus
        self.name = name
        super().__init__(f"{bus}: no message named {name!r} in the DBC")


class FrameLengthError(ProtocolError):
    def __init__(self, message: str, expected: int, actual: int):
        self.message = message
        self.expected = expected
        self.actual = actual
        super().__init__(f"{message}: frame has {actual} data bytes, DBC says {expected}")


class SignalRangeError(ProtocolError):
    def __init__(self, message: str, signal: str, value: float, minimum: float, maximum: float):
        self.message = message
        self.signal = signal
        self.value = value
        self.minimum = minimum
        self.maximum = maximum
        super().__init__(f"{message}.{signal} = {value!r} outside [{minimum}, {maximum}]")


class ChecksumError(ProtocolError):
    def __init__(self, message: str, expected: int, actual: int):
        self.message = message
        self.expected = expected
        self.actual = actual
        super().__init__(f"{message}: checksum 0x{actual:02X}, expected 0x{expected:02X}")


class SequenceError(ProtocolError):
    def __init__(self, message: str, previous: int, actual: int):
        self.message = message
        self.previous = previous
        self.actual = actual
        super().__init__(f"{message}: rolling counter went {previous} -> {actual}")


class EncodeError(ProtocolError):
    def __init__(self, message: str, problem: str):
        self.message = message
        super().__init__(f"{message}: {problem}")
