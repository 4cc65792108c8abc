"""The execution cell (thesis Fig. 2.3, §5.4.2): a Scorbot-like arm holding the spindle, and its diagram."""
