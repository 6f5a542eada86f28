"""Units at the edge of the crane files and the DBC, in SI: litres per minute, bar, standard gravity."""

LPM = 1e-3 / 60.0  # m³/s per L/min
BAR = 1e5          # Pa per bar
G = 9.81           # m/s²
