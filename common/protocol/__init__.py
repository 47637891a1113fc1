"""What crosses the wire: messages, key expressions, codecs and the consensus plan (Table 3)."""
