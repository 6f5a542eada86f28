"""The service-unlock (seed and key) algorithm shared by the valve and the service tool.

The valve issues a 32-bit seed; the tool answers with key(seed). It keeps
casual writes out (a wrong tool, a fuzzer, a mistyped frame), which is what a
seed-and-key exchange on a machine bus is for; it is not cryptography.
"""

MASK32 = 0xFFFFFFFF
_SECRET = 0x43524E48  # "CRNH"


def _rotl(x: int, n: int) -> int:
    return ((x << n) | (x >> (32 - n))) & MASK32


def service_key(seed: int) -> int:
    """The key that unlocks service access for `seed`."""
    x = (seed ^ _SECRET) & MASK32
    for shift in (5, 11, 17):
        x = (_rotl(x, shift) * 0x9E3779B1 + 0x7F4A7C15) & MASK32
    return x
