"""hexcot.api"""
