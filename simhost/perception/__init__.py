"""What the cameras see, posed without physics: scenes with their truth, and data sets of them."""
