"""The thesis's MATLAB relative-navigation correction study (Ch. V, Appendix B)."""
