"""wetgas: physics of dilute wet granular gases.

Layers (imports point down; ARCHITECTURE.md says what each holds): cli -> reproduce ->
figures -> sweep -> runs -> io -> analysis -> tangent -> sim -> theory -> models, with
the shared leaves ``errors`` and ``_jit``.

Conventions: sigma = 1 (particle diameter), m = 1 (particle mass), k_B = 1, and the
granular temperature T is defined by <m v^2 / 2> = D T / 2.  Two-body quantities are
dimensionless: lengths in sigma, relative speeds in v_loss (E_loss = m v_loss^2 / 4).
"""

__version__ = "0.1.0"
