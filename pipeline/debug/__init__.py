"""Debugging tools over traced draws: the stage stepper and histories, the command session, frame views, stage pictures, shader stepping."""
