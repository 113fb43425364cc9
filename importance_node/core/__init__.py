"""Pure types and configuration shared by every layer (stdlib + numpy only)."""
