"""Before voxelizing: which way is up, where the scan's grid starts and which samples belong on it."""
