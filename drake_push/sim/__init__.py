"""The Drake simulation plant (SPEC section 6): object mesh generation and the MultibodyPlant."""
