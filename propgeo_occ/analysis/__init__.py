"""The analysis of a user's file or shape: every body's properties by the RIM and by OCCT,
compared with each other and with the validation properties the file carries."""
