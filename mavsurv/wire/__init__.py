"""The MAVLink wire, shared by the ground-station link and the emulator: the one
pymavlink dialect import (:mod:`~mavsurv.wire.dialect`), hand-parsed mission frames
(:mod:`~mavsurv.wire.frames`) and MAVLink 2 signing keys and checks (:mod:`~mavsurv.wire.signing`).
"""
