"""Zenoh sessions, the asyncio bridge over zenoh's callbacks, and injected network impairments."""
