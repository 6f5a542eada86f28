"""A fitted value with its uncertainty, or the data sheet's value marked as not identified."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Estimate:
    value: float        # the fit's value (SI), or the data sheet's where not identified
    sigma: float        # one standard deviation of the fit (SI; NaN where not identified)
    identified: bool
    unit: str
    note: str = ""      # how it was found, or why not

    @classmethod
    def not_identified(cls, sheet_value: float, unit: str, why: str) -> Estimate:
        return cls(sheet_value, float("nan"), False, unit, why)

    def as_dict(self) -> dict:
        return {"value": self.value, "sigma": self.sigma if self.identified else None,
                "identified": self.identified, "unit": self.unit, "note": self.note}
