"""Engineering tools over the bus, the logs and the valves: service client, bus monitor, MCAP recovery, log
export, replay and analysis, flow calibration, frequency identification, the strategies' energy comparison."""
