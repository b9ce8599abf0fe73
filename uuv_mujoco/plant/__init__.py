"""The MuJoCo plant: model files, frame conversions, the passive-force callback."""
