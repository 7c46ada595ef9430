"""`quaderr error`: the exact error and spectrum of one distortion."""
