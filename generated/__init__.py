"""Generated model set: CasADi Functions of the vehicle model.

Written by `vehicle-eom derive`; do not edit (manifest.json holds the hashes that
`vehicle-eom derive --check` compares). Loaded by vehicle_eom.runtime.
"""
