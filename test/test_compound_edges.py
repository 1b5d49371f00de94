"""Edge cases of compound that the mutation run showed untested, by independent truth."""
