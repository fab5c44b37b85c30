"""A command run on a local Dask cluster of two single-threaded worker processes."""


def on_local_cluster(command, out, *args):
    """Run ``command(out, *args, "--scheduler", ADDRESS)`` with ADDRESS a fresh local cluster's."""
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster:
        command(out, *args, "--scheduler", cluster.scheduler_address)
