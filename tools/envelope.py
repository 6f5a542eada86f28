"""The crane's working envelope as the tools grid it (Münzer §4.3.2): shoulder −10..80°, elbow −20..−150°,
extension 2..7 m, load 0..400 kg; identification and the stability check run over the same points."""

ENVELOPE: dict[str, tuple[float, ...]] = {"shoulder_deg": (-10, 20, 50, 80), "elbow_deg": (-20, -65, -110, -150),
                                          "extension_m": (2.0, 4.5, 7.0), "load_kg": (0, 200, 400)}
