"""Writing a scene graph token by token: the grammar-constrained decode loop and duplicate merging."""
