"""Edge cases of loader.statics that the mutation run showed untested, by independent truth."""
