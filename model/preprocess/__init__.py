"""Scan preprocessing before voxelization: outlier removal, framing and gravity alignment."""
