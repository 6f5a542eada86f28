"""SocketCAN error frames read as what they say about the controller: its error state and what went wrong.

A driver reports bus errors and controller state changes as error frames
(linux/can/error.h): the class in the identifier (controller problem, bus-off,
restarted, no acknowledgement, ...), the controller's detail in data[1] and,
where the driver gives them, the transmit and receive error counters in
data[6] and data[7]. python-can hands them up with `is_error_frame` set and
the class as `arbitration_id`.
"""

from __future__ import annotations

from dataclasses import dataclass

CAN_ERR_TX_TIMEOUT, CAN_ERR_LOSTARB, CAN_ERR_CRTL, CAN_ERR_PROT = 0x001, 0x002, 0x004, 0x008
CAN_ERR_TRX, CAN_ERR_ACK, CAN_ERR_BUSOFF, CAN_ERR_BUSERROR = 0x010, 0x020, 0x040, 0x080
CAN_ERR_RESTARTED, CAN_ERR_CNT = 0x100, 0x200
CRTL_RX_WARNING, CRTL_TX_WARNING = 0x04, 0x08
CRTL_RX_PASSIVE, CRTL_TX_PASSIVE, CRTL_ACTIVE = 0x10, 0x20, 0x40

CLASSES = {CAN_ERR_TX_TIMEOUT: "transmit time-out", CAN_ERR_LOSTARB: "arbitration lost",
           CAN_ERR_CRTL: "controller problem", CAN_ERR_PROT: "protocol violation", CAN_ERR_TRX: "transceiver",
           CAN_ERR_ACK: "no acknowledgement", CAN_ERR_BUSOFF: "bus-off", CAN_ERR_BUSERROR: "bus error",
           CAN_ERR_RESTARTED: "restarted"}
# controller detail → the state it puts the controller in (the most severe first)
STATES = ((CRTL_RX_PASSIVE | CRTL_TX_PASSIVE, "error-passive"), (CRTL_RX_WARNING | CRTL_TX_WARNING, "error-warning"),
          (CRTL_ACTIVE, "error-active"))


@dataclass(frozen=True)
class BusError:
    what: tuple[str, ...]      # the classes the frame names
    state: str | None          # the controller's state it reports: error-active/-warning/-passive, bus-off; None
    tx_errors: int | None      # the error counters, where the driver gives them
    rx_errors: int | None

    def describe(self) -> str:
        counters = "" if self.tx_errors is None else f" (tx {self.tx_errors}, rx {self.rx_errors} errors)"
        return (self.state or "error") + ": " + ", ".join(self.what or ("unspecified",)) + counters


def classify(arbitration_id: int, data: bytes) -> BusError:
    """What an error frame (its class bits and data) says."""
    what = tuple(text for bit, text in CLASSES.items() if arbitration_id & bit)
    state = None
    if arbitration_id & CAN_ERR_BUSOFF:
        state = "bus-off"
    elif arbitration_id & CAN_ERR_RESTARTED:
        state = "error-active"
    elif arbitration_id & CAN_ERR_CRTL and len(data) > 1:
        state = next((name for bits, name in STATES if data[1] & bits), None)
    counted = arbitration_id & CAN_ERR_CNT and len(data) >= 8
    return BusError(what, state, data[6] if counted else None, data[7] if counted else None)
