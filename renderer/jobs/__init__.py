"""Batches of renders: manifests, job state, workers, animations, comparison, warm-up."""
