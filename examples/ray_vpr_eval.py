"""One VPR benchmark evaluation on Ray: Ray tasks behind a `concurrent.futures.Executor`,
the database rows in shards, merged here into the document one process gives.
    python ray_vpr_eval.py DATA_DIR OUT.json [RAY_ADDRESS]"""
import concurrent.futures
import sys

import ray

import submerge


def call(fn, *args):
    return fn(*args)


class RayExecutor(concurrent.futures.Executor):
    """Each `submit` is one Ray task; its `ObjectRef.future()` is the future."""

    def __init__(self, **options):  # e.g. num_cpus=1, max_retries=3
        self.task = ray.remote(**options)(call) if options else ray.remote(call)
        self._max_workers = int(ray.cluster_resources().get("CPU", 1))  # shards= defaults to 4x this

    def submit(self, fn, *args):
        return self.task.remote(fn, *args).future()


def main(data, out, address=None):
    # a running cluster ("ray://head:10001", or "auto" on one of its nodes), or a local one
    ray.init(address=address) if address else ray.init(num_cpus=2, include_dashboard=False)
    result = submerge.vpr_eval(
        database={"method": f"{data}/db.npy"},
        queries=f"{data}/queries.npy",
        positions=f"{data}/positions.npz",
        executor=RayExecutor(max_retries=3),
        threads=1,  # threads per task
    )
    ray.shutdown()
    print(result.table())
    with open(out, "w") as f:
        f.write(result.to_json())


if __name__ == "__main__":
    main(*sys.argv[1:])
