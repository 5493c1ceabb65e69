#!/usr/bin/env python3
"""VPR-methods-evaluation's evaluation step, as its main.py and test_dataset.py do it: the
baseline of `bench/vpr_benchmark.sh` and the oracle of the `vpr-eval` benchmark tests.

Descriptors from `.npy` files (np.load), positions from `.npy` files, lists of image paths
(`path/@utm_east@utm_north@...@.jpg`) or a Patch-NetVLAD `.npz` (utmDb, utmQ); faiss `IndexFlatL2` add + search(max N) for the predictions,
scikit-learn `NearestNeighbors(n_jobs=-1).radius_neighbors` for the positives, and R@N over
all queries (a query without positives is a miss). Writes JSON: R@N in percent and as a
fraction, the predictions, the positives per query, the wall time and the peak memory.

    pip install numpy faiss-cpu scikit-learn
    python3 bench/vpr_benchmark_faiss.py --database db.npy --queries q.npy \
        --db-positions dbp.npy --query-positions qp.npy --json out.json
"""

import argparse
import json
import resource
import time

import numpy as np


def utms(path):
    """Positions from a `.npy` file, or from a list of image paths named
    path/@utm_east@utm_north@...@.jpg as test_dataset.py reads them."""
    if path.endswith(".npy"):
        return np.load(path)
    with open(path) as f:
        paths = f.read().splitlines()
    return np.array([(p.split("@")[1], p.split("@")[2]) for p in paths]).astype(float)


def positions(args):
    if args.positions:
        gt = np.load(args.positions)
        return gt["utmDb"], gt["utmQ"]
    return utms(args.db_positions), utms(args.query_positions)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--database", required=True)
    p.add_argument("--queries", required=True)
    p.add_argument("--positions")
    p.add_argument("--db-positions")
    p.add_argument("--query-positions")
    p.add_argument("--radius", type=float, default=25)
    p.add_argument("--recall-values", default="1,5,10,20")
    p.add_argument("--json", required=True)
    p.add_argument("--no-lists", action="store_true", help="leave the predictions and positives out")
    args = p.parse_args()
    recall_values = [int(v) for v in args.recall_values.split(",")]

    start = time.perf_counter()
    import faiss
    from sklearn.neighbors import NearestNeighbors

    database = np.load(args.database)
    queries = np.load(args.queries)
    utm_db, utm_q = positions(args)
    knn = NearestNeighbors(n_jobs=-1)
    knn.fit(utm_db)
    positives_per_query = knn.radius_neighbors(utm_q, radius=args.radius, return_distance=False)

    index = faiss.IndexFlatL2(database.shape[1])
    index.add(database)
    del database
    _, predictions = index.search(queries, max(recall_values))

    recalls = np.zeros(len(recall_values))
    for query_index, preds in enumerate(predictions):
        for i, n in enumerate(recall_values):
            if np.any(np.isin(preds[:n], positives_per_query[query_index])):
                recalls[i:] += 1
                break
    recalls = recalls / len(queries)
    seconds = time.perf_counter() - start

    out = {
        "recall_at_n": {str(n): r for n, r in zip(recall_values, recalls)},
        "recall_percent": ", ".join(f"R@{n}: {100 * r:.1f}" for n, r in zip(recall_values, recalls)),
        "queries_without_positive": int(sum(len(x) == 0 for x in positives_per_query)),
        "seconds": seconds,
        "peak_memory_bytes": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024,
        "threads": faiss.omp_get_max_threads(),
    }
    if not args.no_lists:
        out["predictions"] = predictions.tolist()
        out["positives"] = [sorted(int(i) for i in x) for x in positives_per_query]
    with open(args.json, "w") as f:
        json.dump(out, f)
    print(out["recall_percent"], f"({seconds:.1f} s)")


if __name__ == "__main__":
    main()
