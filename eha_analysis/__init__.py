"""eha-analysis: workbench for the underwater electro-hydrostatic actuator of Nie et al. (2022).

Modules follow the paper: :mod:`params` (Table 1 and our choices),
:mod:`model` (eqs. 1-6, written once), :mod:`scenario` (section 3.1),
:mod:`plant` (python-control blocks).
"""

__version__ = "0.1.0"
