from glob import glob

from setuptools import find_packages, setup

package_name = 'kcs_drl_agent'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/models', glob('models/*.*')),
        # the benchmark's learned groups (training/ship_policy.py --group)
        ('share/' + package_name + '/models/groups', glob('models/groups/*.*')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='KCS autopilot maintainers',
    maintainer_email='maintainers@kcs-autopilot.org',
    description='DDPG rudder controller: policy, observation builder, agent node, shipped weights.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'agent = kcs_drl_agent.agent_node:main',
        ],
    },
)
