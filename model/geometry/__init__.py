"""Oriented boxes and their measures (overlap, gaps, exact IoU), shared by every part of the model."""
