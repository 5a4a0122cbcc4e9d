description: >
  Sec. II-B-3 (sequential combination, Wang and Slotine): x1' = f(x1, t),
  x2' = f(x2, t) + u(x1) - u(x2); "if f - u is contracting, then x2(t) -> x1(t)". The
  condition, checked here on the instance of tests/contraction/test_sequential.py:
  f = (a - a^3 + b/2 + 0.3 sin t, -b + a^2/5), which does not contract (at the origin
  its Jacobian has the eigenvalue +1), and u = k x with k = 3: f - u contracts on the box
  |a|, |b| <= 1.5 (forward invariant), t in [0, 2 pi] (f is 2 pi-periodic in t). The paper
  names no rate: none is claimed, the verifier reports the best it proves (at most 2,
  the spectral bound at the origin). contraction.sequential.sequential_combination
  proves the same condition and promises the convergence (docs/certify.md, "The rules").
system:
  states: [a, b]
  parameters: {k: 3.0}
  dynamics:
    a: "a - a**3 + 0.5*b + 0.3*sin(t) - k*a"
    b: "-b + 0.2*a**2 - k*b"
region:
  box: {a: [-1.5, 1.5], b: [-1.5, 1.5]}
  time: [0, 6.283185307179586]
property: contraction
