"""Before encoding: which way is up, the walls' direction, where the grid starts, the voxels of each modality."""
