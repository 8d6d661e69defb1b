"""Machine-checked derivations of Omrčen, Žlajpah and Nemec, "Combined torque and velocity control
of a redundant robot system": one module per claim, each with its statement, its assumptions,
every step checked exactly by the computer, and a verdict computed from the steps.

    >>> import proofs
    >>> for r in proofs.run_all():          # doctest: +SKIP
    ...     print(r.name, r.verdict, r.ok)

``python -m proofs`` prints every verdict and exits 1 if a proof does not reach its expected one.
The notation table is ``proofs/NOTATION.md``.
"""

from .core import VERDICTS, Proof, ProofResult, Step, all_proofs, check_zero, run_all

__all__ = ["VERDICTS", "Proof", "ProofResult", "Step", "all_proofs", "check_zero", "run_all"]
