"""The vehicle layer: the vehicle's forces, written once, read by the analytic model, the MuJoCo
plant's passive callback and the laws (:mod:`.hydrodynamics`)."""
