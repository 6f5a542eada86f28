"""Engineering tools over the bus, the logs and the valves: service client, bus monitor, MCAP recovery, log
export, replay and re-simulation, columnar decoding and analysis, flow calibration, frequency identification,
the strategies' energy comparison, and the robust stability check (Kharitonov) of the coupled joint loops."""
