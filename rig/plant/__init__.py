"""The plant: the crane's mechanics, hydraulics, valves and supply as compiled physics (see `dynamics`)."""
