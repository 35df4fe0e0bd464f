"""Propulsion.fmu's slave script: the class is quadcosim/fmus/slaves/propulsion.py (why:
quadcosim/fmus/slaves/__init__.py).

Its imports of `quadcosim.` are rewritten by quadcosim/fmus/build.py to the uniquely named package the FMU
carries.
"""

from quadcosim.fmus.slaves import hold
from quadcosim.fmus.slaves.propulsion import Propulsion

hold(lambda: Propulsion)  # one reference to this module's namespace per fmi2Instantiate
