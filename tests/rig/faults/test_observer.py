"""The observer keeps every DTC of every DM1, also the second and third of one sent by BAM, so a scenario's
`dm1_spn` check sees them all."""

from cranehil.model.crane import CRANE_DIR, load_crane
from cranehil.rig.faults.observer import ObserverNode
from cranehil.runtime.runner import LocalRunner
from tests.runtime.helpers import CODECS, private_ports
from tests.runtime.test_diagnostics import FAULTS, Reporter


def test_every_dtc_of_a_multi_packet_dm1_is_observed():
    observer = ObserverNode(load_crane(CRANE_DIR / "hmf680.toml"), CODECS)
    LocalRunner([Reporter({0.0: [], 0.2: FAULTS}), observer], private_ports(), 0.01).run_in_process(0.6)
    assert [(source, spn, fmi) for _, source, spn, fmi in observer.seen.dm1] == [
        (0x81, d.spn, d.fmi) for d in FAULTS]
    assert observer.seen.dm1[0][0] > 0.2 + 0.1   # complete once its second packet came, 100 ms after the announcement
