"""Solves QPs exported by ctrl/tests/static_states.rs with quadprog 0.1.14 (Goldfarb–Idnani,
the solver family the lab's IHWBC uses) and prints each solution.

stdin: JSON list of {"P", "q", "A", "b", "G", "h"} (row-major lists) for
min ½xᵀPx + qᵀx s.t. A x = b, G x >= h. stdout: JSON list of solution vectors.
"""
import json
import sys

import numpy as np
import quadprog

out = []
for qp in json.load(sys.stdin):
    P, q = np.array(qp["P"]), np.array(qp["q"])
    A, b = np.array(qp["A"]).reshape(-1, len(q)), np.array(qp["b"])
    G, h = np.array(qp["G"]).reshape(-1, len(q)), np.array(qp["h"])
    P = 0.5 * (P + P.T)
    # quadprog: min ½xᵀGx - aᵀx  s.t.  Cᵀx >= b, the first meq rows equalities
    C = np.vstack([A, G]).T
    x = quadprog.solve_qp(P, -q, C, np.concatenate([b, h]), meq=A.shape[0])[0]
    out.append(x.tolist())
print(json.dumps(out))
