"""Robot models: decision variables -> states -> domain points, running cost, constraints."""
