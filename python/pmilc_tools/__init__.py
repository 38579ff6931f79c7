"""Python tools for the pmilc controller daemon."""
