"""Recordings: the recorder node, the MCAP layout and its writer process, the raw-frame format, the python-can
`.mcap` plugin, and the readers (frames in time order, frame and signal columns) that the tools use."""
