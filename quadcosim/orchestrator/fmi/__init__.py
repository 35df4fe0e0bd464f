"""What an FMU declares (its modelDescription) and its instances, FMI 2.0 and FMI 3.0."""
