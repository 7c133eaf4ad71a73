"""Small shared test utilities."""


def rk4(f, x0, dt, steps):
    """Classic fixed-step RK4 for x' = f(x), an integrator independent of the engine's."""
    x = x0.copy()
    for _ in range(steps):
        k1 = f(x)
        k2 = f(x + 0.5 * dt * k1)
        k3 = f(x + 0.5 * dt * k2)
        k4 = f(x + dt * k3)
        x = x + (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return x
