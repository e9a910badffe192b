"""Reports: thesis figures, claims, reproduction."""
