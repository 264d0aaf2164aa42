"""hexcot.costmodel"""
