"""hexcot.planner"""
