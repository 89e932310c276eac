"""_design"""
