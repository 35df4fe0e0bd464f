"""The slave classes of the three pythonfmu FMUs, out of their slave scripts.

pythonfmu 0.7.0 executes an FMU's slave script again at every fmi2Instantiate (its `findClass`, in
the C++ of libpythonfmu-export.so) and keeps what that makes alive: it never releases the list of
each class's method resolution order nor the strings it builds from it, so a class defined in the
script is made anew and kept at every instantiation, with its functions and their code (95-150
Python blocks and 2.8 kB of malloc per instance, measured). Here the class is made once, when
this package is first imported, and the script only imports it: what an instantiation keeps is
pythonfmu's own list and strings (about 40 blocks).

findClass also releases, at every instantiation, one reference to the script module's namespace
that it never took (the borrowed result of PyModule_GetDict): the functions a script defines
hold the references that make up for it. A script that defines none has its namespace freed
after a few instantiations, and the host crashes (measured: at the second). So each script hands
one function to `hold` per execution: one small object per instance, in place of a class.
"""

from collections.abc import Callable

_HELD: list[Callable] = []


def hold(function: Callable) -> None:
    """Keep `function`, made by a slave script's execution, for as long as the process lives."""
    _HELD.append(function)
