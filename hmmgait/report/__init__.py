"""What a decode writes for the user: the decode CSV and the decode figure."""
