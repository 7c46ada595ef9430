"""Generator of calibration_v1.json and calibration_v1_angles.csv (run with quaderr 0.x, format 1).

Run once from a checkout whose calibration format is version 1 (main before issue 13's
calibration kinds, commit 5d90c0e):  PYTHONPATH=<that checkout>/src python make_v1.py
The JSON is what that version wrote; the CSV holds samples and the angles it corrected them to.
"""

import numpy as np

from quaderr import Distortion
from quaderr.sensor import Calibration

truth = Distortion(cos_offset=0.03, sin_offset=-0.02, sin_amplitude=1.04,
                   sin_phase=np.radians(1.5), cos_harmonics={3: (0.01, 0.4)})
rng = np.random.default_rng(7)
reference = np.linspace(0, 2 * np.pi, 4000, endpoint=False)
s, c = truth.signals(reference + 0.3)
s, c = s + 1e-3 * rng.standard_normal(s.size), c + 1e-3 * rng.standard_normal(s.size)
cal = Calibration.fit(s, c, reference, harmonics=3)
with open("calibration_v1.json", "w") as handle:
    handle.write(cal.to_json())
pick = slice(0, 4000, 40)
angles = cal.correct(s[pick], c[pick])
np.savetxt("calibration_v1_angles.csv", np.column_stack([s[pick], c[pick], angles]),
           delimiter=",", header="sin,cos,corrected_angle", comments="", fmt="%.17g")
