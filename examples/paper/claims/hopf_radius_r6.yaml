description: >
  The same oscillator certificate in the radius r itself: metric 1 on v = 1/r**2 is
  the metric (dv/dr)**2 = 4 r**-6 on r, and with it dr/dt = r (gamma**2 - r**2)
  contracts at 2 gamma**2 = 2 at every r > 0 (m' f + 2 m f' = -4 gamma**2 m, SymPy in
  tests/test_paper_claims.py), on 0.3 <= r <= 1.5 here. Intervals prove 1.98, within
  1 % of it (the verifier stops at that tolerance; the exact 2 is the value at every
  point, which a strict interval test cannot reach), so the claim is 1.97.
system:
  states: [r]
  parameters: {gamma: 1.0}
  dynamics:
    r: "r*(gamma**2 - r**2)"
region:
  box:
    r: [0.3, 1.5]
property: contraction
metric: [["4*r**-6"]]
rate: 1.97
