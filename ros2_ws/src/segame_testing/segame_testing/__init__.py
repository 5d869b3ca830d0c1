"""What the tests and the benches share: small sites for the solver and an attacker written apart from segame's
(no segame import), to check the solver against. Never imported by a node."""
