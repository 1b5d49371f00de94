"""
Edge cases of compound.py that the mutation run shows untested, by independent truth.

No tests yet: compound.py has not been through scripts/mutation.sh. The file is in the
[mutmut] test selection of setup.cfg already, so that tests added here for its
survivors are re-tested by mutmut without discarding the recorded results
(doc/validation.md, "Mutation testing").
"""
