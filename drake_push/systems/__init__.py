"""Drake ``LeafSystem``s of the online controller (SPEC section 5), one per module."""
