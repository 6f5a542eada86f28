"""J1939-81 address claim for a node with a fixed preferred address.

The node claims its address at start-up and answers a request for the
address-claimed PGN. When another node claims the same address, the lower
64-bit NAME wins; a node that loses and is not arbitrary-address capable sends
"cannot claim" (from the null address 254) and stops transmitting. The NAME's
reserved bit is sent as 0 (J1939-81) and counts in the comparison like every
other bit, as the kernel's J1939 stack and other ECUs compare the 8 bytes.
"""

from __future__ import annotations

from dataclasses import dataclass

NAME_FIELDS = ("IdentityNumber", "ManufacturerCode", "EcuInstance", "FunctionInstance", "Function", "Reserved",
               "VehicleSystem", "VehicleSystemInstance", "IndustryGroup", "ArbitraryAddressCapable")
_LAYOUT = {"IdentityNumber": (0, 21), "ManufacturerCode": (21, 11), "EcuInstance": (32, 3),
           "FunctionInstance": (35, 5), "Function": (40, 8), "Reserved": (48, 1), "VehicleSystem": (49, 7),
           "VehicleSystemInstance": (56, 4), "IndustryGroup": (60, 3), "ArbitraryAddressCapable": (63, 1)}


def name_value(fields: dict[str, float]) -> int:
    """The 64-bit NAME as an integer (lower wins arbitration)."""
    return sum((int(fields[k]) & ((1 << n) - 1)) << start for k, (start, n) in _LAYOUT.items())


@dataclass
class AddressClaim:
    address: int
    name_fields: dict[str, int]
    claimed: bool = False
    lost: bool = False

    @property
    def name(self) -> int:
        return name_value(self.name_fields)

    def contend(self, other_fields: dict[str, float], other_source: int) -> bool:
        """A claim from another node arrived; True if we must (re)send ours."""
        if other_source != self.address or self.lost:
            return False
        if name_value(other_fields) < self.name:
            self.lost = True
            self.claimed = False
            return False
        return True
