description: >
  Sec. III-A-2, Eq. canonical_system_andronov as the paper writes it, in Cartesian
  coordinates: x1' = (gamma^2 - (x1^2 + x2^2)) x1 - x2/tau, x2' = x1/tau +
  (gamma^2 - (x1^2 + x2^2)) x2 (gamma = 1, tau = 1). The paper: transverse contracting
  on R^2 without the origin (no metric, no rate named). Checked with metric I on a box
  of the right half plane, 0.8 <= x1 <= 1.5, |x2| <= 0.3 (the verifier's regions are
  boxes; an annulus is not one), the same metric as hopf_identity_annulus.yaml in polar
  coordinates (I = diag(1, r^2) there): no rate is claimed, the verifier reports the
  tightest. The box is not forward invariant (the flow rotates out of it); the claim is
  the differential inequality on it.
system:
  states: [x1, x2]
  parameters: {gamma: 1.0, tau: 1.0}
  dynamics:
    x1: "(gamma**2 - (x1**2 + x2**2))*x1 - x2/tau"
    x2: "x1/tau + (gamma**2 - (x1**2 + x2**2))*x2"
region:
  box: {x1: [0.8, 1.5], x2: [-0.3, 0.3]}
property: transverse_contraction
metric: [[1, 0], [0, 1]]
