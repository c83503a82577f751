"""The benchmark harness behind ``python -m bench``: scenarios, reference, peers, runs, report."""
