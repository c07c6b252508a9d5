# The few module-level names of pybullet that toe_env uses (pybullet ships no types);
# everything else goes through a BulletClient (stubs/pybullet_utils/bullet_client.pyi).
from typing import Any

DIRECT: int
GUI: int

class error(Exception): ...

def getConnectionInfo(physicsClientId: int = ...) -> dict[str, Any]: ...
