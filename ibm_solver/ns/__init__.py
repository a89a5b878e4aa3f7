"""The incompressible Navier-Stokes core: staggered stretched grid, discrete operators, tridiagonal and
Poisson solvers, boundary conditions, the RK3 / Crank-Nicolson time stepper, the flow state, the domain
decomposition, and the hook (``body_hook``) through which immersed bodies act on the flow.  Nothing here
knows of case files, bodies or outputs."""
