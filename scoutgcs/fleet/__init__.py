"""Several vehicles on one task: shares of the work, and parallel upload and verification."""
