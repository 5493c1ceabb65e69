"""One VPR benchmark evaluation on a Dask cluster: the database rows in shards, one task
each, merged here into the document one process gives.
    python dask_vpr_eval.py DATA_DIR OUT.json [SCHEDULER_ADDRESS]"""
import sys

from dask.distributed import Client, LocalCluster

import submerge


def main(data, out, address=None):
    # a running cluster (e.g. "tcp://scheduler:8786", or dask_jobqueue's SLURMCluster), or a local one
    client = Client(address) if address else Client(LocalCluster(n_workers=2, threads_per_worker=1))
    with client:
        result = submerge.vpr_eval(
            database={"method": f"{data}/db.npy"},
            queries=f"{data}/queries.npy",
            positions=f"{data}/positions.npz",
            executor=client,  # any concurrent.futures.Executor; shards= defaults to its workers x 4
            threads=1,        # threads per task
        )
    print(result.table())
    with open(out, "w") as f:
        f.write(result.to_json())


if __name__ == "__main__":  # (worker processes import this file again)
    main(*sys.argv[1:])
