"""Physical components of the articulated truck, one concept a module.

* `sources` — the PEM stack, the ultracapacitor pack and the lithium pack (section 3.1);
* `drive` — the hub-motor drives and the DC-bus distribution node (Table 4);
* `road` — the road load of eq. (28) with the grade under the vehicle as an input.
"""
from .drive import BusDistribution, HubMotorDrive
from .road import GradedRoad
from .sources import FARADAY, M_H2, LithiumPack, PEMStack, UltracapacitorPack

__all__ = ["FARADAY", "M_H2", "BusDistribution", "GradedRoad", "HubMotorDrive", "LithiumPack", "PEMStack",
           "UltracapacitorPack"]
