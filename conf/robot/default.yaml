# The simulated arm (models/arm3dof.xml) and its robustness variations.
payload_mass: 0.0     # kg, point mass at the tool tip
mass_scale: 1.0       # scales every link mass and inertia
friction_scale: 1.0   # scales viscous damping and Coulomb friction
