"""The rig's nodes by name, as `cranehil up` starts them, `cranehil node` serves one and `--join` leaves one to
another program (a light module: the commands' --help lists them without loading the rig)."""

NODE_NAMES = ("Plant", "Valve0", "Valve1", "Valve2", "Valve3", "Controller", "Operator", "Recorder")


JUDGED_BY = ("Operator", "Recorder")   # the nodes that judge a run in one process: never joined from outside there


def joined_nodes(spec: str, in_process: bool = False, realtime: bool = False) -> tuple[str, ...]:
    """The rig nodes a comma-separated `--join` names (each answers the rig clock's ticks from outside); a run in
    one process (`in_process`) keeps its judges, the operator and the recorder. Lockstep only (not `realtime`)."""
    if realtime:
        raise ValueError("--join takes part in lockstep; without --realtime (a real ECU runs on its own clock)")
    names = tuple(s.strip() for s in spec.split(",") if s.strip())
    allowed = [n for n in NODE_NAMES if not (in_process and n in JUDGED_BY)]
    unknown = [n for n in names if n not in allowed]
    if unknown or not names:
        raise ValueError(f"--join: {', '.join(unknown) or 'no node'}: name nodes of {', '.join(allowed)}"
                         + (" (the operator and the recorder judge the run: join them with cranehil up)"
                            if set(unknown) & set(JUDGED_BY) else ""))
    return tuple(n for n in NODE_NAMES if n in names)
