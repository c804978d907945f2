"""The ground-station side of MAVLink: addresses, the message pump, mission upload,
download, verify and start (:class:`VehicleLink`, pymavlink), the adaptive re-send timer
(:mod:`~mavsurv.link.retransmit`), installing a signing key (:mod:`~mavsurv.link.signing`)
and the MAVSDK backend.

>>> from mavsurv.link import parse_address
>>> parse_address("udp", "127.0.0.1:14550").port
14550
"""

from __future__ import annotations

from mavsurv.link.address import Address as Address
from mavsurv.link.address import parse_address as parse_address
from mavsurv.link.records import LinkParams as LinkParams
from mavsurv.link.records import UploadResult as UploadResult
from mavsurv.link.signing import setup_signing as setup_signing
from mavsurv.link.vehicle_link import VehicleLink as VehicleLink
