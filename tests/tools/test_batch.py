"""The batch engine on a real local Dask cluster: results in the items' order, a run that raises is an outcome."""

import math

from cranehil.tools.batch import batch


def test_every_item_has_its_outcome_in_order_and_an_error_does_not_end_the_batch(dask_cluster):
    seen = []
    outcomes = batch(math.sqrt, [4.0, -1.0, 9.0, 16.0], client=dask_cluster, progress=seen.append)
    assert [o.index for o in outcomes] == [0, 1, 2, 3]
    assert [o.value for o in outcomes] == [2.0, None, 3.0, 4.0]
    assert outcomes[1].error.startswith("ValueError: math domain error")
    assert sorted(o.index for o in seen) == [0, 1, 2, 3]   # progress heard of each, errors included
