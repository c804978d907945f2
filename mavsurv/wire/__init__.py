"""The MAVLink wire, shared by the ground-station link and the emulator: the one
pymavlink dialect import (:mod:`~mavsurv.wire.dialect`) and hand-parsed mission frames
(:mod:`~mavsurv.wire.frames`).
"""
