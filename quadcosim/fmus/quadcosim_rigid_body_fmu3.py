"""RigidBody.fmu's FMI 3.0 slave script: the FMI 2.0 slave class behind an FMI 3.0 Block
(quadcosim/fmus/fmi3/).

pythonfmu3 imports this script once per process and finds the class by its line below, which must
name Fmi3Slave. Its imports of `quadcosim.` are rewritten by quadcosim/fmus/build.py to the uniquely named
package the FMU carries.
"""

from pythonfmu3 import Fmi3Slave

from quadcosim.fmus.fmi3.block import Block
from quadcosim.fmus.slaves.rigid_body import RigidBody as Fmi2RigidBody


class RigidBody(Block, Fmi3Slave):
    """RigidBody.fmu (FMI 3.0): the FMI 2.0 slave of quadcosim/fmus/slaves/rigid_body.py."""

    slave = Fmi2RigidBody
