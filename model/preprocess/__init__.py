"""Before voxelizing: where the scan's grid starts and which samples belong on it."""
