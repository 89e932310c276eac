"""_solvers"""
