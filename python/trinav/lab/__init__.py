"""The lab around the stack: scenarios and their files, comparisons, figures, the command line."""
