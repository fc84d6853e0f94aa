"""Checkpoints: the typed ``config.json``, saving and loading a directory, fresh models of named sizes."""
