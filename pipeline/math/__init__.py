"""The lecture's math: transforms, orientations, quaternions, SQT and cameras (column vectors, GL conventions)."""
