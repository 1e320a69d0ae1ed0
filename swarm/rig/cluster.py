"""`swarm run --scheduler`: the rig on the workers of a Dask cluster.

The launcher's supervisor with :class:`swarm.rig.remote.RemoteRig` as its spawner: placed by
swarm.scenario.placement, each process binding its worker's address; every process writes in a
directory of its own host, shipped into the run directory as it goes. Here, not in the
launcher, so that the launcher knows no cluster and swarm.rig.remote no launcher.
"""

from __future__ import annotations

import sys
from pathlib import Path

from swarm.errors import UsageError, UserError
from swarm.rig import launcher, remote
from swarm.runs.summarydoc import Summary
from swarm.scenario.model import Scenario
from swarm.scenario.placement import UnknownWorker, host_of, pins_by_address, place
from swarm.scenario.wiring import HostAddresses, RunOptions, resolve


def run(scn: Scenario, out: Path, opts: RunOptions) -> Summary:
    """Run the whole rig on the cluster at ``opts.scheduler``; returns summary.json's
    content."""
    assert opts.scheduler is not None
    scn = launcher.checked(scn)
    if scn.signing.key_file is None:
        print("swarm run: warning: a swarm spread over hosts without a signing key: any host "
              "that reaches the OBCs can change their parameters (signing: in the scenario)",
              file=sys.stderr, flush=True)
    client = remote.connect(opts.scheduler)
    rig = None
    try:
        workers = remote.workers_of(client)
        if not workers:
            raise UserError(f"--scheduler {opts.scheduler}: the cluster has no workers")
        try:
            pinned = pins_by_address(scn.placement, remote.worker_names(client))
        except UnknownWorker as exc:
            raise UsageError(f"{scn.source}: placement.{exc.name}: no worker of that name in "
                             f"the cluster at {opts.scheduler} (it has "
                             f"{', '.join(exc.known) or 'none'})") from None
        placement = place(scn.n, workers, pinned)
        hosts = HostAddresses(host_of(placement.rig),
                              tuple(host_of(w) for w in placement.obcs))
        # every path relative: each process writes in its own directory on its host
        resolved = resolve(scn, opts, Path("."), hosts)
        layout = launcher.prepare(out, scn, resolved)
        rig = remote.RemoteRig(client, placement, layout.root)
        summary = launcher.supervised(launcher.Supervisor(resolved.scenario, layout, opts,
                                                          spawner=rig, resolved=resolved))
    finally:
        if rig is None:
            client.close()
    if rig.problem is not None:
        print(f"swarm run: warning: {rig.problem}", file=sys.stderr, flush=True)
    return summary
