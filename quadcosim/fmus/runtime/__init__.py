"""What every quadcosim pythonfmu slave adds to pythonfmu 0.7.0, one module per job.

  description.py  variables declared from an interface table, and a complete modelDescription
                  (UnitDefinitions, ModelStructure Outputs and InitialUnknowns, capabilities, GUID)
  values.py       checked values: a setter never raises; a refused value is logged and kept
                  pending, and every doStep discards until the variable gets a good value
  lifecycle.py    calls in the wrong state refused, and doStep guarded: its checks of t and h, any
                  exception of the physics a logged fmi2Discard (never pythonfmu's fmi2Fatal)
  batched.py      get and set of a list of value references in one go
  state.py        the FMU state (get/set/serialize): every variable, the time, the pending errors
                  and each slave's internal state
  derivatives.py  input rates and output derivatives: partner variables, which the FMU's own
                  library (quadcosim/fmus/shim/) sets and gets for the two FMI derivative calls
  base.py         SlaveBase, which composes them, and `once`

Shipped inside the FMUs as `_quadcosim_<fmu>_<hash>.fmus.runtime` (see quadcosim/fmus/build.py).
"""
